#pragma once
/// @file
/// PX4 ULog (.ulg) reader and writer (file format version 1, little endian).
///
/// The reader parses the header, flag bits, format definitions (nested types, arrays, padding),
/// info, multi-info, parameter and default-parameter messages, subscriptions (multi-instance
/// topics), data, logging, tagged logging, sync and dropout messages. Every failure names the
/// problem and the file offset. As the ULog specification asks of a parser: unknown message types
/// are skipped (counted in warnings()), a log that ends inside a message keeps what came before
/// (a warning), appended data (flag bits' appended_offsets) is read as part of the data section,
/// and unknown incompatible flag bits are an error.

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "flight_log.hpp"

namespace mars::identify {

/// One field of a message format.
struct ULogField {
  std::string type;  ///< basic type name or nested format name
  std::string name;
  int arrayLength{0};  ///< 0: scalar
  int offset{0};       ///< byte offset inside the message (after layout)
  int elementSize{0};
  bool nested{false};
};

struct ULogFormat {
  std::string name;
  std::vector<ULogField> fields;
  int size{-1};    ///< total bytes, -1 until laid out
  int minSize{0};  ///< bytes without trailing padding (PX4 omits it in data messages)
};

/// A subscription ('A' message) and all its data samples (raw bytes, format size each).
struct ULogSubscription {
  std::uint16_t msgId{0};
  std::uint8_t multiId{0};
  std::string name;
  const ULogFormat* format{nullptr};
  std::vector<std::uint8_t> data;    ///< samples back to back
  std::vector<std::size_t> offsets;  ///< file offset of each sample's message
  std::size_t samples{0};
};

/// Where a (possibly nested, indexed) field lives, e.g. "esc[2].esc_rpm" or "q[0]".
struct ULogLocator {
  int offset{-1};
  std::string type;
  bool valid() const { return offset >= 0; }
};

class ULogFile {
 public:
  ULogFile() = default;
  ULogFile(const ULogFile&) = delete;  // subscriptions point into formats_
  ULogFile& operator=(const ULogFile&) = delete;
  ULogFile(ULogFile&&) = default;
  ULogFile& operator=(ULogFile&&) = default;

  /// Parses a whole file held in memory.
  Error parse(const std::uint8_t* bytes, std::size_t size);
  /// Reads a file of at most maxBytes (the parsed file takes about twice its size in memory).
  Error parseFile(const std::string& path, std::size_t maxBytes = kDefaultMemoryBudget);

  int version() const { return version_; }
  std::uint64_t startTimestampUs() const { return start_; }
  const std::map<std::string, std::string>& info() const { return info_; }
  const std::map<std::string, double>& parameters() const { return params_; }
  const std::vector<std::string>& logMessages() const { return logs_; }
  const std::vector<ULogSubscription>& subscriptions() const { return subs_; }
  std::size_t dropouts() const { return dropouts_; }
  /// What the reader skipped: unknown message types, a truncated last message.
  const std::vector<std::string>& warnings() const { return warnings_; }

  /// The subscription of topic name with the given instance, or nullptr.
  const ULogSubscription* find(std::string_view name, int multiId = 0) const;
  /// Resolves a field path in a format; invalid locator if absent.
  ULogLocator locate(const ULogFormat& fmt, std::string_view path) const;
  /// Sample i of a located numeric field, converted to double.
  static double value(const ULogSubscription& s, std::size_t i, const ULogLocator& loc);

 private:
  Error layout();
  int layoutFormat(ULogFormat& f, int depth);

  int version_{0};
  std::uint64_t start_{0};
  std::map<std::string, ULogFormat> formats_;
  std::vector<ULogSubscription> subs_;
  std::map<std::string, std::string> info_;
  std::map<std::string, double> params_;
  std::vector<std::string> logs_;
  std::size_t dropouts_{0};
  std::vector<std::string> warnings_;
};

/// Extracts the streams the fit needs: rotor speeds from esc_status (esc[i].esc_rpm) or
/// multi-instance rpm topics (rpm -> rad/s), vehicle_local_position (vx, vy, vz),
/// vehicle_attitude (q), vehicle_angular_velocity (xyz) or sensor_combined (gyro_rad), and the
/// accelerometer from vehicle_acceleration (xyz) or sensor_combined (accelerometer_m_s2).
/// Every missing topic is named. The esc_status slot of each motor comes from
/// esc[i].actuator_function (Motor1..N, PX4 1.13 on) when the log names every motor once, else
/// from the slot order (warned when the field is there but names no such order); samples in which
/// a motor's ESC is not flagged online (esc_online_flags) or its slot is beyond esc_count (each
/// in a log that sets it) are skipped and counted, and a log whose esc_count never reaches the
/// motors' slots is an error (a vehicle with more rotors than the log). A repeated time
/// stamp keeps the first sample (counted); time going backwards, a non-finite value or one beyond
/// its Plausible magnitude is an error naming the topic, the field and the message's file offset,
/// or, with dropBad (--drop-bad-rows), a sample skipped and counted in the warnings.
Error flightLogFromULog(const ULogFile& ulog, int rotors, FlightLog& out, bool dropBad = false);

/// Writes ULog files (used by tests and by tools that convert logs). Builds the file in memory.
class ULogWriter {
 public:
  explicit ULogWriter(std::uint64_t startUs = 0);
  /// 'F': "name:type field;type field;…" (the text after "name:" as PX4 writes it).
  void format(const std::string& name, const std::string& fields);
  /// 'I' info with a string value ("char[len] key").
  void info(const std::string& key, const std::string& value);
  /// 'P' parameter, float or int32.
  void parameter(const std::string& name, float value);
  void parameter(const std::string& name, std::int32_t value);
  /// 'A' subscription; returns its msg_id.
  std::uint16_t subscribe(const std::string& name, std::uint8_t multiId = 0);
  /// 'D' data message: payload bytes in the format's layout (timestamp first).
  void data(std::uint16_t msgId, const std::vector<std::uint8_t>& payload);
  /// 'L' logged string.
  void log(std::uint8_t level, std::uint64_t timestampUs, const std::string& text);
  /// 'O' dropout of the given duration, ms.
  void dropout(std::uint16_t ms);
  const std::vector<std::uint8_t>& bytes() const { return out_; }
  bool write(const std::string& path) const;

 private:
  void message(char type, const std::vector<std::uint8_t>& body);
  std::vector<std::uint8_t> out_;
  std::uint16_t nextId_{0};
};

/// Little-endian payload builder for ULogWriter::data.
class ULogPayload {
 public:
  template <typename T> ULogPayload& put(T v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
    return *this;
  }
  ULogPayload& pad(std::size_t n) {
    bytes_.insert(bytes_.end(), n, 0);
    return *this;
  }
  const std::vector<std::uint8_t>& bytes() const { return bytes_; }

 private:
  std::vector<std::uint8_t> bytes_;
};

}  // namespace mars::identify
