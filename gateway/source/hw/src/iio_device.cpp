#include "gateway/source/hw/iio_device.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "gateway/source/hw/hw_status.hpp"

namespace agw::gateway::source::hw {
namespace {

constexpr std::array<std::string_view, IioDevice::kRoles> kRoleNames = {"sin_p", "sin_n", "cos_p",
                                                                        "cos_n"};
constexpr std::string_view kTimestamp = "in_timestamp";

template <typename... Args>
void say(std::string* what, fmt::format_string<Args...> f, Args&&... args) {
  if (what != nullptr) *what = fmt::format(f, std::forward<Args>(args)...);
}

std::string_view reason(const std::error_code& ec) noexcept {
  // std::error_code::message() allocates; strerror does not (and is what users know).
  if (ec.category() == std::system_category()) return std::strerror(ec.value());
  return ec.category().name();
}

std::string_view role_channel(const HwSourceConfig& c, std::size_t role) noexcept {
  switch (role) {
    case 0:
      return c.channels.sin_p;
    case 1:
      return c.channels.sin_n;
    case 2:
      return c.channels.cos_p;
    default:
      return c.channels.cos_n;
  }
}

FixedPath attr(std::string_view dir, std::string_view chan, std::string_view suffix) noexcept {
  FixedPath p;
  if (!dir.empty()) p.append(dir).append("/");
  p.append(chan).append(suffix);
  return p;
}

bool parse_device_number(std::string_view dir_name, unsigned& n) noexcept {
  constexpr std::string_view prefix = "iio:device";
  if (!dir_name.starts_with(prefix) || dir_name.size() == prefix.size()) return false;
  n = 0;
  for (char c : dir_name.substr(prefix.size())) {
    if (c < '0' || c > '9') return false;
    n = n * 10 + static_cast<unsigned>(c - '0');
  }
  return true;
}

}  // namespace

FixedPath shared_attr_prefix(std::string_view chan) noexcept {
  FixedPath p;
  for (std::size_t i = 0; i < chan.size(); ++i) {
    const char c = chan[i];
    const bool digit = c >= '0' && c <= '9';
    if (digit && i > 0) {
      const char prev = chan[i - 1];
      const bool after_name = (prev >= 'a' && prev <= 'z') || (prev >= '0' && prev <= '9');
      // digits that end a channel-type word ("voltage0") are the channel number
      std::size_t j = i;
      while (j < chan.size() && chan[j] >= '0' && chan[j] <= '9')
        ++j;
      if (after_name && (j == chan.size() || chan[j] == '-' || chan[j] == '_')) {
        i = j - 1;
        continue;
      }
    }
    p.append(std::string_view(&chan[i], 1));
  }
  return p;
}

void IioDevice::close() noexcept {
  if (open_ && buffered_ && dir_.is_open()) (void)dir_.write_int("buffer/enable", 0);
  for (auto& ch : ch_) {
    if (ch.raw_fd >= 0) ::close(ch.raw_fd);
    ch = Channel{};
  }
  if (node_fd_ >= 0) ::close(node_fd_);
  node_fd_ = -1;
  ts_.reset();
  record_bytes_ = 0;
  freq_hz_ = 0.0;
  dir_.close();
  root_.close();
  open_ = false;
}

std::expected<void, SourceError> IioDevice::open(const HwSourceConfig& cfg) {
  std::string what;
  if (auto ec = open_device(cfg, &what)) return std::unexpected(SourceError{ec, std::move(what)});
  return {};
}

std::error_code IioDevice::reopen(const HwSourceConfig& cfg) noexcept {
  return open_device(cfg, nullptr);
}

std::error_code IioDevice::open_device(const HwSourceConfig& cfg, std::string* what) noexcept {
  close();
  buffered_ = cfg.capture == CaptureMode::kBuffered;
  if (auto ec = locate(cfg, what)) {
    close();
    return ec;
  }
  auto ec = buffered_ ? setup_buffered(cfg, what) : setup_polled(cfg, what);
  if (ec) {
    close();
    return ec;
  }
  open_ = true;
  return {};
}

std::error_code IioDevice::locate(const HwSourceConfig& cfg, std::string* what) noexcept {
  const std::string_view dev = cfg.device;
  if (dev.empty()) {
    say(what, "hw: no IIO device configured (HwSourceConfig::device is empty)");
    return HwErrc::kConfigInvalid;
  }
  dir_path_.clear();
  dir_name_.clear();
  if (dev.find('/') != std::string_view::npos) {
    dir_path_.append(dev);
    const auto slash = dev.find_last_of('/', dev.size() > 1 ? dev.size() - 2 : 0);
    std::string_view base = dev.substr(slash + 1);
    if (base.ends_with('/')) base.remove_suffix(1);
    dir_name_.append(base);
  } else {
    if (auto ec = root_.open(FixedPath(cfg.sysfs_root).c_str())) {
      say(what,
          "hw: IIO sysfs directory {} cannot be opened: {} (kernel without IIO, or no ADC "
          "driver loaded)",
          cfg.sysfs_root, reason(ec));
      return HwErrc::kDeviceNotFound;
    }
    if (dev.starts_with("iio:device")) {
      dir_name_.append(dev);
    } else {
      // Match the `name` attribute of every iio:device* entry.
      std::string seen;  // only filled for the message
      FixedPath found;
      std::size_t matches = 0;
      const auto ec = root_.for_each_entry([&](std::string_view entry) {
        unsigned n = 0;
        if (!parse_device_number(entry, n)) return true;
        std::array<char, 64> buf{};
        const FixedPath rel = attr(entry, "name", "");
        auto name = root_.read_text(rel.c_str(), buf);
        if (!name) return true;
        if (*name == dev) {
          if (matches++ == 0) found.append(entry);
        } else if (what != nullptr) {
          seen += fmt::format("{}'{}' ({})", seen.empty() ? "" : ", ", *name, entry);
        }
        return true;
      });
      if (ec) {
        say(what, "hw: cannot list {}: {}", cfg.sysfs_root, reason(ec));
        return HwErrc::kDeviceNotFound;
      }
      if (matches == 0) {
        say(what, "hw: IIO device '{}' not found: no {}/iio:device*/name says '{}' ({})", dev,
            cfg.sysfs_root, dev, seen.empty() ? "no IIO devices at all" : "found " + seen);
        return HwErrc::kDeviceNotFound;
      }
      if (matches > 1) {
        say(what, "hw: {} IIO devices are named '{}'; configure the device by path (e.g. {}/{})",
            matches, dev, cfg.sysfs_root, found.view());
        return HwErrc::kConfigInvalid;
      }
      dir_name_.append(found.view());
    }
    dir_path_.append(cfg.sysfs_root).join(dir_name_.view());
  }
  if (!dir_path_.ok() || !dir_name_.ok()) {
    say(what, "hw: IIO device path too long: {}", dev);
    return HwErrc::kPathTooLong;
  }
  if (auto ec = dir_.open(dir_path_.c_str())) {
    say(what, "hw: IIO device {} does not exist ({})", dir_path_.view(), reason(ec));
    return HwErrc::kDeviceNotFound;
  }
  std::array<char, 64> buf{};
  auto name = dir_.read_text("name", buf);
  if (!name) {
    say(what, "hw: {}/name cannot be read ({}): not an IIO device directory", dir_path_.view(),
        reason(name.error()));
    return HwErrc::kAttributeMissing;
  }
  name_len_ = std::min(name->size(), name_.size());
  std::memcpy(name_.data(), name->data(), name_len_);
  return {};
}

std::error_code IioDevice::read_scale_offset(std::string_view chan, Channel& ch,
                                             std::string* what) noexcept {
  const FixedPath own = attr("", chan, "_scale");
  const FixedPath shared_prefix = shared_attr_prefix(chan);
  const FixedPath shared = attr("", shared_prefix.view(), "_scale");
  auto scale = dir_.read_double(own.c_str());
  if (!scale && scale.error() != std::errc::no_such_file_or_directory) {
    say(what, "hw: {}/{} unparsable or unreadable ({})", dir_path_.view(), own.view(),
        reason(scale.error()));
    return HwErrc::kAttributeInvalid;
  }
  if (!scale) scale = dir_.read_double(shared.c_str());
  if (!scale) {
    if (scale.error() == std::errc::no_such_file_or_directory) {
      say(what, "hw: IIO device {} has neither {}/{} nor {}/{}: cannot convert to volts",
          dir_name_.view(), dir_path_.view(), own.view(), dir_path_.view(), shared.view());
      return HwErrc::kAttributeMissing;
    }
    say(what, "hw: {}/{} unparsable or unreadable ({})", dir_path_.view(), shared.view(),
        reason(scale.error()));
    return HwErrc::kAttributeInvalid;
  }
  ch.scale = *scale;

  const FixedPath own_off = attr("", chan, "_offset");
  const FixedPath shared_off = attr("", shared_prefix.view(), "_offset");
  for (const FixedPath* p : {&own_off, &shared_off}) {
    auto off = dir_.read_double(p->c_str());
    if (off) {
      ch.offset = *off;
      return {};
    }
    if (off.error() != std::errc::no_such_file_or_directory) {
      say(what, "hw: {}/{} unparsable or unreadable ({})", dir_path_.view(), p->view(),
          reason(off.error()));
      return HwErrc::kAttributeInvalid;
    }
  }
  ch.offset = 0.0;
  return {};
}

std::error_code IioDevice::setup_polled(const HwSourceConfig& cfg, std::string* what) noexcept {
  for (std::size_t r = 0; r < kRoles; ++r) {
    const std::string_view chan = role_channel(cfg, r);
    if (chan.empty()) continue;
    Channel& ch = ch_[r];
    const FixedPath raw = attr("", chan, "_raw");
    auto fd = dir_.open_attr(raw.c_str());
    if (!fd) {
      say(what, "hw: IIO device {} has no channel {} for {} ({}/{}: {})", dir_name_.view(), chan,
          kRoleNames[r], dir_path_.view(), raw.view(), reason(fd.error()));
      return HwErrc::kAttributeMissing;
    }
    ch.raw_fd = *fd;
    ch.used = true;
    if (auto ec = read_scale_offset(chan, ch, what)) return ec;
  }
  return {};
}

std::error_code IioDevice::set_sampling_frequency(const HwSourceConfig& cfg,
                                                  std::string* what) noexcept {
  // The device's own attribute, or the trigger's (hrtimer / sysfs triggers carry it).
  FixedPath where;
  const SysfsDir* base = &dir_;
  SysfsDir trig_dir;
  if (dir_.exists("sampling_frequency")) {
    where.append("sampling_frequency");
  } else if (dir_.exists("in_voltage_sampling_frequency")) {
    where.append("in_voltage_sampling_frequency");
  } else if (!cfg.trigger.empty()) {
    if (!root_.is_open()) (void)root_.open(FixedPath(cfg.sysfs_root).c_str());
    FixedPath trig;
    (void)root_.for_each_entry([&](std::string_view entry) {
      if (!entry.starts_with("trigger")) return true;
      std::array<char, 64> buf{};
      auto name = root_.read_text(attr(entry, "name", "").c_str(), buf);
      if (name && *name == cfg.trigger) {
        trig.append(entry);
        return false;
      }
      return true;
    });
    if (trig.view().empty() || trig_dir.open(trig.c_str(), &root_)) {
      say(what,
          "hw: cannot set sampling frequency: neither {}/sampling_frequency nor a "
          "{}/trigger*/sampling_frequency of trigger '{}' exists",
          dir_path_.view(), cfg.sysfs_root, cfg.trigger);
      return HwErrc::kAttributeMissing;
    }
    base = &trig_dir;
    where.append("sampling_frequency");
  } else {
    say(what,
        "hw: cannot set sampling frequency {} Hz: {}/sampling_frequency does not exist (the "
        "rate comes from the trigger: configure one)",
        cfg.sampling_frequency_hz, dir_path_.view());
    return HwErrc::kAttributeMissing;
  }
  if (auto ec = base->write_double(where.c_str(), cfg.sampling_frequency_hz)) {
    say(what, "hw: writing {} Hz to {} failed: {}", cfg.sampling_frequency_hz, where.view(),
        reason(ec));
    return ec;
  }
  auto back = base->read_double(where.c_str());
  freq_hz_ = back ? *back : cfg.sampling_frequency_hz;
  return {};
}

std::error_code IioDevice::open_node(const HwSourceConfig& cfg, std::string* what) noexcept {
  unsigned n = 0;
  if (!parse_device_number(dir_name_.view(), n)) {
    say(what, "hw: {} is not an iio:deviceN directory", dir_path_.view());
    return HwErrc::kConfigInvalid;
  }
  FixedPath node(cfg.dev_dir);
  node.join(dir_name_.view());
  if (!node.ok()) return HwErrc::kPathTooLong;
  node_fd_ = ::open(node.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (node_fd_ < 0) {
    const int e = errno;
    if (e == ENOENT) {
      say(what,
          "hw: {} does not exist: IIO device {} ('{}') has no character device (devtmpfs not "
          "mounted, or a udev rule renamed it)",
          node.view(), dir_name_.view(), device_name());
      return HwErrc::kDeviceNodeMissing;
    }
    say(what, "hw: {} cannot be opened: {}{}", node.view(), std::strerror(e),
        e == EACCES  ? " (add the service user to the group owning it, e.g. via a udev rule)"
        : e == EBUSY ? " (another process holds the buffer)"
                     : "");
    return std::error_code(e, std::system_category());
  }
  return {};
}

std::error_code IioDevice::setup_buffered(const HwSourceConfig& cfg, std::string* what) noexcept {
  if (!dir_.exists("buffer/enable")) {
    say(what,
        "hw: IIO device {} ('{}') has no buffer ({}/buffer/enable missing); use the polled "
        "capture mode",
        dir_name_.view(), device_name(), dir_path_.view());
    return HwErrc::kAttributeMissing;
  }
  if (auto ec = dir_.write_int("buffer/enable", 0)) {
    say(what, "hw: disabling the buffer of {} failed ({}/buffer/enable: {})", dir_name_.view(),
        dir_path_.view(), reason(ec));
    return ec;
  }

  // Disable every scan element we do not use, so that the record layout is ours alone.
  SysfsDir scan;
  if (auto ec = scan.open("scan_elements", &dir_)) {
    say(what, "hw: IIO device {} has no {}/scan_elements ({})", dir_name_.view(), dir_path_.view(),
        reason(ec));
    return HwErrc::kAttributeMissing;
  }
  std::string available;  // for the message only
  std::error_code list_error;
  (void)scan.for_each_entry([&](std::string_view entry) {
    if (!entry.ends_with("_en")) return true;
    const std::string_view chan = entry.substr(0, entry.size() - 3);
    if (what != nullptr) available += fmt::format("{}{}", available.empty() ? "" : ", ", chan);
    bool ours = cfg.use_timestamp && chan == kTimestamp;
    for (std::size_t r = 0; r < kRoles; ++r)
      ours = ours || chan == role_channel(cfg, r);
    if (!ours) {
      const FixedPath rel(entry);
      if (auto ec = scan.write_int(rel.c_str(), 0)) list_error = ec;
    }
    return true;
  });
  if (list_error) {
    say(what, "hw: disabling unused scan elements of {} failed: {}", dir_name_.view(),
        reason(list_error));
    return list_error;
  }

  std::array<ScanSlot, kRoles + 1> slots{};
  std::size_t n_slots = 0;
  auto enable_slot = [&](std::string_view chan, const char* role_name,
                         ScanSlot& slot) -> std::error_code {
    const FixedPath en = attr("", chan, "_en");
    if (!scan.exists(en.c_str())) {
      say(what,
          "hw: IIO device {} has no scan element {} for {} ({}/scan_elements/{} missing; "
          "it has: {})",
          dir_name_.view(), chan, role_name, dir_path_.view(), en.view(),
          available.empty() ? "none" : available);
      return HwErrc::kAttributeMissing;
    }
    if (auto ec = scan.write_int(en.c_str(), 1)) {
      say(what, "hw: enabling {}/scan_elements/{} failed: {}", dir_path_.view(), en.view(),
          reason(ec));
      return ec;
    }
    const FixedPath idx = attr("", chan, "_index");
    auto index = scan.read_int(idx.c_str());
    if (!index || *index < 0) {
      say(what, "hw: {}/scan_elements/{} missing or unparsable", dir_path_.view(), idx.view());
      return index ? make_error_code(HwErrc::kAttributeInvalid) : HwErrc::kAttributeMissing;
    }
    const FixedPath ty = attr("", chan, "_type");
    std::array<char, 64> buf{};
    auto text = scan.read_text(ty.c_str(), buf);
    if (!text) {
      say(what, "hw: {}/scan_elements/{} missing ({})", dir_path_.view(), ty.view(),
          reason(text.error()));
      return HwErrc::kAttributeMissing;
    }
    auto type = parse_scan_type(*text);
    if (!type) {
      say(what,
          "hw: {}/scan_elements/{} = '{}' is not an IIO scan type this decoder knows "
          "([be|le]:[s|u]bits/storage[Xrepeat]>>shift)",
          dir_path_.view(), ty.view(), *text);
      return type.error();
    }
    slot.index = static_cast<std::uint32_t>(*index);
    slot.type = *type;
    return {};
  };

  for (std::size_t r = 0; r < kRoles; ++r) {
    const std::string_view chan = role_channel(cfg, r);
    if (chan.empty()) continue;
    Channel& ch = ch_[r];
    if (auto ec = enable_slot(chan, kRoleNames[r].data(), ch.slot)) return ec;
    if (auto ec = read_scale_offset(chan, ch, what)) return ec;
    ch.used = true;
  }
  const FixedPath ts_en = attr("", kTimestamp, "_en");
  if (cfg.use_timestamp && scan.exists(ts_en.c_str())) {
    ScanSlot ts{};
    if (auto ec = enable_slot(kTimestamp, "the timestamp", ts)) return ec;
    if (ts.type.storage_bits != 64) {
      say(what, "hw: {}/scan_elements/in_timestamp_type is not 64-bit", dir_path_.view());
      return HwErrc::kScanTypeInvalid;
    }
    ts_ = ts;
  }

  if (!cfg.trigger.empty()) {
    if (auto ec = dir_.write_text("trigger/current_trigger", cfg.trigger)) {
      say(what, "hw: setting trigger '{}' failed ({}/trigger/current_trigger: {})", cfg.trigger,
          dir_path_.view(), reason(ec));
      return ec == std::errc::no_such_file_or_directory ? make_error_code(HwErrc::kAttributeMissing)
                                                        : ec;
    }
    // The kernel accepts an unknown name silently when no trigger is set (oldtrig == NULL ==
    // the lookup result): read it back.
    std::array<char, 64> buf{};
    auto now_set = dir_.read_text("trigger/current_trigger", buf);
    if (!now_set || *now_set != cfg.trigger) {
      say(what,
          "hw: trigger '{}' not found: {}/trigger/current_trigger reads '{}' after writing it "
          "(list triggers: {}/trigger*/name)",
          cfg.trigger, dir_path_.view(), now_set ? *now_set : std::string_view("?"),
          cfg.sysfs_root);
      return HwErrc::kDeviceNotFound;
    }
  }
  if (cfg.sampling_frequency_hz > 0.0) {
    if (auto ec = set_sampling_frequency(cfg, what)) return ec;
  } else {
    auto f = dir_.read_double("sampling_frequency");
    freq_hz_ = f ? *f : 0.0;
  }
  if (ts_ && !cfg.timestamp_clock.empty() && dir_.exists("current_timestamp_clock")) {
    if (auto ec = dir_.write_text("current_timestamp_clock", cfg.timestamp_clock)) {
      say(what, "hw: setting {}/current_timestamp_clock to '{}' failed: {}", dir_path_.view(),
          cfg.timestamp_clock, reason(ec));
      return ec;
    }
  }
  if (cfg.buffer_length > 0) {
    if (auto ec = dir_.write_int("buffer/length", cfg.buffer_length)) {
      say(what, "hw: setting {}/buffer/length to {} failed: {}", dir_path_.view(),
          cfg.buffer_length, reason(ec));
      return ec;
    }
  }
  if (cfg.watermark > 0) {
    if (auto ec = dir_.write_int("buffer/watermark", cfg.watermark)) {
      say(what, "hw: setting {}/buffer/watermark to {} failed: {}", dir_path_.view(), cfg.watermark,
          reason(ec));
      return ec;
    }
  }

  for (std::size_t r = 0; r < kRoles; ++r) {
    if (ch_[r].used) slots[n_slots++] = ch_[r].slot;
  }
  if (ts_) slots[n_slots++] = *ts_;
  auto bytes = compute_scan_layout(std::span<ScanSlot>(slots.data(), n_slots));
  if (!bytes) {
    say(what, "hw: scan elements of {} have duplicate indices", dir_path_.view());
    return bytes.error();
  }
  record_bytes_ = *bytes;
  std::size_t k = 0;
  for (std::size_t r = 0; r < kRoles; ++r) {
    if (ch_[r].used) ch_[r].slot = slots[k++];
  }
  if (ts_) ts_ = slots[k];

  if (auto ec = open_node(cfg, what)) return ec;
  if (auto ec = dir_.write_int("buffer/enable", 1)) {
    say(what, "hw: enabling the buffer of {} failed ({}/buffer/enable: {}){}", dir_name_.view(),
        dir_path_.view(), reason(ec),
        ec == std::errc::invalid_argument ? " — is a trigger set? (trigger/current_trigger)" : "");
    return ec;
  }
  return {};
}

double IioDevice::volts(PinRole role, const std::byte* record) const noexcept {
  const Channel& ch = ch_[static_cast<std::size_t>(role)];
  if (!ch.used) return 0.0;
  const auto raw = decode_scan_value(ch.slot.type, record + ch.slot.offset);
  return (static_cast<double>(raw) + ch.offset) * ch.scale * 1e-3;
}

std::int64_t IioDevice::timestamp_ns(const std::byte* record) const noexcept {
  return ts_ ? decode_scan_value(ts_->type, record + ts_->offset) : 0;
}

std::expected<double, std::error_code> IioDevice::read_raw_volts(PinRole role) noexcept {
  const Channel& ch = ch_[static_cast<std::size_t>(role)];
  if (!ch.used) return 0.0;
  std::array<char, 32> buf{};
  ssize_t n;
  do {
    n = ::pread(ch.raw_fd, buf.data(), buf.size(), 0);
  } while (n < 0 && errno == EINTR);
  if (n < 0) return std::unexpected(std::error_code(errno, std::system_category()));
  auto raw = parse_attr_int(std::string_view(buf.data(), static_cast<std::size_t>(n)));
  if (!raw) return std::unexpected(raw.error());
  return (static_cast<double>(*raw) + ch.offset) * ch.scale * 1e-3;
}

}  // namespace agw::gateway::source::hw
