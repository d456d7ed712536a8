// gateway/source/hw/iio_device.hpp — one IIO ADC through sysfs and its character device
// (Documentation/ABI/testing/sysfs-bus-iio, Documentation/iio/iio_devbuf.rst).
//
// Contract:
//  - open() finds the device (by `name` attribute, directory name or path), configures it and
//    opens it; on failure the error's message names exactly what is missing — the path.
//    reopen() does the same without a message and does not allocate, so that read() can
//    reconnect.
//  - Buffered: the buffer is disabled, every scan element except the configured channels (and
//    in_timestamp when wanted) is disabled, trigger / sampling_frequency / timestamp clock /
//    length / watermark are written when configured, the layout is computed from the *_index and
//    *_type attributes, /dev/iio:deviceN is opened O_NONBLOCK, then the buffer is enabled.
//  - Volts: V = (raw + offset) · scale / 1000. The IIO ABI gives in_voltage* in millivolts after
//    scale and offset; scale is <chan>_scale or the shared <type>_scale (in_voltage_scale),
//    offset likewise, 0 when absent. Channels with a repeat count use their first repetition.
//  - close() disables the buffer (best effort) and closes every descriptor; safe twice.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>

#include "gateway/source/hw/hw_config.hpp"
#include "gateway/source/hw/scan_format.hpp"
#include "gateway/source/hw/sysfs_dir.hpp"
#include "gateway/source/sample_source.hpp"

namespace agw::gateway::source::hw {

/// Sensor pin a configured channel measures (index into IioChannelNames order).
enum class PinRole : std::uint8_t { kSinP = 0, kSinN = 1, kCosP = 2, kCosN = 3 };

class IioDevice {
 public:
  static constexpr std::size_t kRoles = 4;

  IioDevice() noexcept = default;
  ~IioDevice() { close(); }
  IioDevice(const IioDevice&) = delete;
  IioDevice& operator=(const IioDevice&) = delete;

  std::expected<void, SourceError> open(const HwSourceConfig& cfg);
  std::error_code reopen(const HwSourceConfig& cfg) noexcept;
  void close() noexcept;

  [[nodiscard]] bool is_open() const noexcept { return open_; }
  /// The character device (buffered mode), -1 otherwise.
  [[nodiscard]] int fd() const noexcept { return node_fd_; }
  [[nodiscard]] std::size_t record_bytes() const noexcept { return record_bytes_; }
  [[nodiscard]] bool has_timestamp() const noexcept { return ts_.has_value(); }
  /// sampling_frequency as read back after writing it (drivers round); 0 when unknown.
  [[nodiscard]] double sampling_frequency_hz() const noexcept { return freq_hz_; }
  /// "iio:device0"
  [[nodiscard]] std::string_view dir_name() const noexcept { return dir_name_.view(); }
  /// The device's `name` attribute.
  [[nodiscard]] std::string_view device_name() const noexcept { return {name_.data(), name_len_}; }
  /// True when `role` is measured (the N pins may be absent with differential channels).
  [[nodiscard]] bool has_role(PinRole role) const noexcept {
    return ch_[static_cast<std::size_t>(role)].used;
  }

  /// Volts of `role` in one scan record (record_bytes() long). 0 for an absent role.
  [[nodiscard]] double volts(PinRole role, const std::byte* record) const noexcept;
  /// The in_timestamp value of a record, ns.
  [[nodiscard]] std::int64_t timestamp_ns(const std::byte* record) const noexcept;

  /// Polled mode: reads <chan>_raw of `role` now and converts it to volts.
  [[nodiscard]] std::expected<double, std::error_code> read_raw_volts(PinRole role) noexcept;

  /// False when the device's sysfs directory has gone (device unregistered).
  [[nodiscard]] bool present() const noexcept { return dir_.exists("name"); }

 private:
  struct Channel {
    bool used = false;
    ScanSlot slot{};
    double scale = 1.0;
    double offset = 0.0;
    int raw_fd = -1;
  };

  // The steps of open() and reopen(): a message into *what when what is non-null.
  std::error_code open_device(const HwSourceConfig& cfg, std::string* what) noexcept;
  std::error_code locate(const HwSourceConfig& cfg, std::string* what) noexcept;
  std::error_code setup_buffered(const HwSourceConfig& cfg, std::string* what) noexcept;
  std::error_code setup_polled(const HwSourceConfig& cfg, std::string* what) noexcept;
  std::error_code read_scale_offset(std::string_view chan, Channel& ch, std::string* what) noexcept;
  std::error_code set_sampling_frequency(const HwSourceConfig& cfg, std::string* what) noexcept;
  std::error_code open_node(const HwSourceConfig& cfg, std::string* what) noexcept;

  SysfsDir root_;
  SysfsDir dir_;
  FixedPath dir_path_;  ///< full path of the device directory (for messages)
  FixedPath dir_name_;  ///< "iio:deviceN"
  std::array<char, 64> name_{};
  std::size_t name_len_ = 0;
  std::array<Channel, kRoles> ch_{};
  std::optional<ScanSlot> ts_;
  std::size_t record_bytes_ = 0;
  double freq_hz_ = 0.0;
  int node_fd_ = -1;
  bool buffered_ = false;
  bool open_ = false;
};

/// The attribute prefix shared by all channels of a type: "in_voltage0" → "in_voltage",
/// "in_voltage0-voltage1" → "in_voltage-voltage" (channel numbers removed).
[[nodiscard]] FixedPath shared_attr_prefix(std::string_view chan) noexcept;

}  // namespace agw::gateway::source::hw
