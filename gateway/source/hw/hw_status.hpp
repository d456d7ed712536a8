// gateway/source/hw/hw_status.hpp — the one place where the hw source names its error codes,
// its latched status flags, its extra counters and the states of the TMAG6181 turn counter.
//
// Error codes are std::error_code values of category "agw.hw"; operating-system failures keep
// their errno (std::system_category) so that messages say what the kernel said. "Not started"
// is the interface's SourceErrc::kNotStarted (gateway/source/sample_source.hpp).
#pragma once

#include <cstdint>
#include <string_view>
#include <system_error>
#include <type_traits>

namespace agw::gateway::source::hw {

enum class HwErrc : int {
  kConfigInvalid = 1,  ///< HwSourceConfig is inconsistent (message says which field)
  kDeviceNotFound,     ///< no IIO device with that name, or the given path does not exist
  kAttributeMissing,   ///< a sysfs attribute the configuration needs is absent
  kAttributeInvalid,   ///< a sysfs attribute could not be parsed
  kScanTypeInvalid,    ///< a scan_elements/*_type string is not a format this decoder knows
  kDeviceNodeMissing,  ///< the character device (/dev/iio:deviceN) is absent
  kDeviceLost,         ///< the device vanished or failed while running (reconnect pending)
  kDataTimeout,        ///< no scan record for HwSourceConfig::data_timeout
  kGpioUnavailable,    ///< GPIO chip or line cannot be opened / requested
  kPathTooLong,        ///< a sysfs or device path does not fit the fixed path buffer
  kBusy,               ///< a TURNS pulse sequence is already running
};

[[nodiscard]] const std::error_category& hw_category() noexcept;
[[nodiscard]] std::error_code make_error_code(HwErrc e) noexcept;

/// Latched status bits, collected since the last HwSource::take_flags() call. They tell the
/// pipeline *why* counters moved; the counters themselves are the reliable record.
namespace hw_flag {
inline constexpr std::uint32_t kDeviceLost = 1u << 0;    ///< IIO device lost (read error/timeout)
inline constexpr std::uint32_t kShortRead = 1u << 1;     ///< a read ended inside a scan record
inline constexpr std::uint32_t kOverrun = 1u << 2;       ///< samples lost (EOVERFLOW or ts gap)
inline constexpr std::uint32_t kTurnsInvalid = 1u << 3;  ///< TURNS count not valid (carrier lost…)
inline constexpr std::uint32_t kEdgesLost = 1u << 4;  ///< a GPIO edge was missed (same edge twice)
inline constexpr std::uint32_t kLateEdge = 1u << 5;   ///< a GPIO edge arrived after its sample
inline constexpr std::uint32_t kGpioError = 1u << 6;  ///< a GPIO read or request failed
inline constexpr std::uint32_t kBadTimestamp = 1u << 7;  ///< non-increasing IIO timestamp (dropped)
inline constexpr std::uint32_t kReconnected = 1u << 8;   ///< the device came back
}  // namespace hw_flag

/// Counters beyond SourceCounters (monotonic, never reset while the source exists).
struct HwCounters {
  std::uint64_t reconnect_attempts = 0;    ///< re-open attempts after a loss (failed or not)
  std::uint64_t eoverflow = 0;             ///< reads that returned EOVERFLOW
  std::uint64_t timestamp_gaps = 0;        ///< timestamp gaps that revealed lost samples
  std::uint64_t bad_timestamps = 0;        ///< records dropped for a non-increasing timestamp
  std::uint64_t edges = 0;                 ///< GPIO edges taken from the kernel
  std::uint64_t edges_lost = 0;            ///< same-direction edges twice in a row on one line
  std::uint64_t late_edges = 0;            ///< edges older than the sample already delivered
  std::uint64_t edge_queue_overflows = 0;  ///< edges applied early because the queue was full
  std::uint64_t gpio_errors = 0;           ///< failed GPIO reads / requests
  std::uint64_t turns_glitches = 0;        ///< TURNS spikes shorter than min_pulse, removed
  std::uint64_t turns_bad_periods = 0;     ///< TURNS periods outside the carrier tolerance
  std::uint64_t turns_ambiguous = 0;       ///< TURNS duties between two counts (not used)
  std::uint64_t turns_carrier_losses = 0;  ///< valid → lost transitions of the TURNS carrier
  std::uint64_t turns_pulses = 0;          ///< enable/reset pulses driven on TURNS
  std::uint64_t dropped_asleep = 0;        ///< samples dropped while SLEEP is asserted / settling
};

/// State of the TMAG6181 turn-counter read-out.
enum class TurnsState : std::uint8_t {
  kDisabled,        ///< no TURNS line configured (TMAG6180, or counter not used)
  kDriving,         ///< the gateway holds TURNS low (enable/reset pulse in progress)
  kWaitingCarrier,  ///< no count confirmed yet (after start, a pulse or a loss)
  kValid,           ///< count confirmed and the carrier is present
  kCarrierLost,     ///< no valid PWM period for lost_after_periods
};

[[nodiscard]] std::string_view to_string(TurnsState s) noexcept;

}  // namespace agw::gateway::source::hw

template <>
struct std::is_error_code_enum<agw::gateway::source::hw::HwErrc> : std::true_type {};
