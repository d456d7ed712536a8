#!/usr/bin/env bash
# protocol/tests/data/capture_candump.sh — records the real can-utils test data of this directory:
# frames encoded by dbc-tool from dbc/angle_gateway.dbc (plus unknown ids, remote, extended and
# CAN FD frames) are sent with cansend on vcan0 while candump records them in the log format
# (-L) and in several screen formats. Runs inside scripts/vcan-run (a UML guest when the host
# has no CAN). Usage: capture_candump.sh BUILD_DIR   (BUILD_DIR holds protocol/tools/dbc-tool)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd -P)
repo=$(cd "$here/../../.." && pwd -P)
build=$(cd "${1:?usage: capture_candump.sh BUILD_DIR}" && pwd -P)
tool=$build/protocol/tools/dbc-tool
dbc=$repo/dbc/angle_gateway.dbc
out=$(mktemp -d)

enc() { "$tool" encode "$dbc" "$@"; }
frames=(
  "$(enc AngleData Crc=0 AliveCounter=0 Status=OK SecurityDisabled=SECURED Angle=0 Turns=0 Velocity=0)"
  "$(enc AngleData Crc=0x5A AliveCounter=1 Status=DEGRADED SecurityDisabled=DISABLED Angle=123.45 Turns=-3 Velocity=-90.5)"
  "$(enc AngleData Crc=255 AliveCounter=14 Status=FAULT SecurityDisabled=SECURED Angle=SNA Turns=8191 Velocity=65535)"
  "$(enc Diagnostics Crc=1 AliveCounter=2 RadiusOutOfRange=1 OffsetDrift=0 HallMismatch=1 Saturated=0 SensorStale=0 CalibrationInvalid=1 TxOverflow=0 DiagnosticBand=0 SignalStuck=0 CanErrorState=ERROR_PASSIVE Radius=99.8 OffsetDriftSin=-12.3 OffsetDriftCos=4.5)"
  "$(enc CalCommand Command=START_CALIBRATION Method=HARMONIC_CONSTANT_SPEED Revolutions=5 HarmonicOrders=0)"
  "$(enc CalCommand Command=ADD_POINT ReferenceAngle=90)"
  "$(enc CalCommand Command=SEND_KEY Key=0xDEADBEEF)"
  "$(enc CalCommand Command=ABORT)"
  "$(enc CalResponse Command=REQUEST_SEED Result=ACK CalState=IDLE SecurityState=LOCKED Seed=0x12345678)"
  "$(enc CalResponse Command=READ_PARAMETER Result=ACK CalState=FITTED SecurityState=UNLOCKED ParameterIndex=BETA_DEG ParameterValue=-0.75)"
  "$(enc CalResponse Command=CALIBRATION_PROGRESS Result=ACK CalState=COLLECTING SecurityState=UNLOCKED Progress=40 CollectedRevolutions=2 CollectedPoints=0)"
  "6F0#63"               # unknown command value, short frame
  "123#DEADBEEF"         # id not in the DBC
  "6F0#R"                # remote frame
  "7FF#R3"
  "12345678#0102030405"  # extended id
  "190##1001122334455667788990A0B"  # CAN FD (BRS), 12 bytes, with the AngleData id
)

ip link set vcan0 mtu 72  # CAN FD on vcan0
candump -L vcan0 >"$out/log" &
pids=$!
candump vcan0 >"$out/screen" &
pids+=" $!"
candump -t a -a vcan0 >"$out/screen_ta" &
pids+=" $!"
candump -t d -x vcan0 >"$out/screen_tdx" &
pids+=" $!"
candump -S -i vcan0 >"$out/screen_si" &
pids+=" $!"
sleep 0.5
for f in "${frames[@]}"; do
  cansend vcan0 "$f"
  sleep 0.01
done
sleep 0.5
kill $pids
wait 2>/dev/null || true
cp "$out/log" "$here/angle_gateway_candump.log"
cp "$out/screen" "$here/angle_gateway_screen.txt"
cp "$out/screen_ta" "$here/angle_gateway_screen_ta.txt"
cp "$out/screen_tdx" "$here/angle_gateway_screen_tdx.txt"
cp "$out/screen_si" "$here/angle_gateway_screen_si.txt"
printf '%s\n' "${frames[@]}" >"$here/angle_gateway_sent.txt"
rm -rf "$out"
wc -l "$here"/angle_gateway_*
