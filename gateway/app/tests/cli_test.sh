#!/usr/bin/env bash
# angle-gateway's command line and start-up refusals, on the host (no CAN needed: every case
# stops before the CAN socket is opened). Usage: cli_test.sh ANGLE_GATEWAY REPO
set -uo pipefail
gw=$1
repo=$2
work=$(mktemp -d "${TMPDIR:-/tmp}/agw-cli.XXXXXX")
trap 'rm -rf "$work"' EXIT
failures=0

# expect NAME STATUS REGEX -- CMD...: CMD exits with STATUS and its stdout+stderr match REGEX.
expect() {
  local name=$1 want=$2 regex=$3
  shift 4
  local out rc
  out=$("$@" 2>&1)
  rc=$?
  if [[ $rc != "$want" ]]; then
    printf 'FAIL %s: exit status %s, expected %s\n%s\n' "$name" "$rc" "$want" "$out"
    failures=$((failures + 1))
  elif ! grep -Eq -- "$regex" <<<"$out"; then
    printf 'FAIL %s: output does not match /%s/:\n%s\n' "$name" "$regex" "$out"
    failures=$((failures + 1))
  else
    printf 'ok   %s\n' "$name"
  fi
}

dbc=$repo/dbc/angle_gateway.dbc
printf '[dbc]\npath = "%s"\n[security]\nenabled = false\n' "$dbc" >"$work/base.toml"

expect help 0 'Options:' -- "$gw" --help
for opt in --config --interface --source --store --dbc --insecure; do
  expect "help lists $opt" 0 "$opt" -- "$gw" --help
done
expect "unknown option" 2 'unknown|not expected|extras' -- "$gw" --frobnicate
expect "missing config file" 2 'nope.toml' -- "$gw" --config "$work/nope.toml"

printf '[can]\ninterfce = "vcan0"\n' >"$work/typo.toml"
expect "unknown key with file:line:col" 2 "typo.toml:2:1: unknown key 'can.interfce'" -- \
  "$gw" --config "$work/typo.toml"

printf '[source]\nkind = "hw"\n' >"$work/hw-nodev.toml"
expect "hw without a device" 2 '\[hw\] .*device' -- "$gw" --config "$work/hw-nodev.toml" --dbc "$dbc"

cat "$work/base.toml" >"$work/hw.toml"
printf '[hw]\ndevice = "no-such-adc"\nsysfs_root = "%s/sys"\n' "$work" >>"$work/hw.toml"
mkdir -p "$work/sys"
expect "missing hw device names it (--source hw)" 1 'no-such-adc' -- \
  "$gw" --config "$work/hw.toml" --source hw

sed 's/Velocity/Speed/g' "$dbc" >"$work/no-velocity.dbc"
expect "DBC without a needed signal" 1 "message 'AngleData' has no signal 'Velocity'" -- \
  "$gw" --config "$work/base.toml" --dbc "$work/no-velocity.dbc"

expect "missing DBC file" 1 'nothere.dbc' -- "$gw" --config "$work/base.toml" --dbc "$work/nothere.dbc"

printf 't_s,sin_p,sin_n,cos_p,cos_n,q0,q1\n0,1,1,1,1,0,0\n0.001,1,1,1,1,2,0\n' >"$work/bad.csv"
expect "malformed replay file with file:line:col" 1 'bad.csv:3:' -- \
  "$gw" --config "$work/base.toml" --source "replay:$work/bad.csv"

expect "bad --source" 2 "--source 'camera'" -- "$gw" --config "$work/base.toml" --source camera

printf '[dbc]\npath = "%s"\n[security]\nkey_file = "%s/absent.key"\n' "$dbc" "$work" >"$work/sec.toml"
expect "missing key file refuses to start" 1 'absent.key' -- "$gw" --config "$work/sec.toml"

printf '[sim]\nscenario = "no-such-scenario"\n' >>"$work/base.toml"
expect "unknown scenario" 1 'no-such-scenario' -- "$gw" --config "$work/base.toml"

if ((failures)); then
  echo "$failures check(s) failed"
  exit 1
fi
echo "all checks passed"
