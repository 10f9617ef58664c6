#pragma once
// Strict reading of TOML tables: every key that is read is remembered, and finish() rejects the keys
// that nobody read, so a misspelt key is an error instead of a silently ignored setting.
//
//   amb::config::TableReader r(table, "link");            // path used in messages
//   double vf = r.number("velocity_factor", 0.66, amb::config::in_range(0.0, 1.0, false, true));
//   r.finish();                                            // throws on unknown keys
//
// Every error is an amb::ConfigError naming the full key and the value:
//   "link.velocity_factor = 1.4: must be in (0, 1]"
// A range that follows from the rig file says where it comes from:
//   r.number("to_rpm", std::nullopt, amb::config::in_range(0, 18000, false, false, "the rig's
//   max_speed_rpm")) "plant.speed.to_rpm = 1e+308: must be in [0, 18000] (the rig's max_speed_rpm)"
// NaN and infinity are refused for every number, before any check.
// Values read (and defaults filled in) are recorded in `resolved()`, from which config.resolved.toml
// is written.
#include <toml++/toml.h>

#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/util/error.hpp"

namespace amb::config {

/// A check on a number; returns an empty string if fine, else the reason ("must be > 0").
using NumberCheck = std::function<std::string(double)>;

NumberCheck positive();      // > 0
NumberCheck non_negative();  // >= 0
/// lo <= v <= hi (open ends exclude the bound); `source`, if given, says where the range comes from and is
/// appended to the reason in parentheses ("must be in [0, 18000] (the rig's max_speed_rpm)").
NumberCheck in_range(double lo, double hi, bool lo_open = false, bool hi_open = false,
                     const std::string& source = "");

/// Throws ConfigError "`key` = VALUE: reason" unless `v` is finite and passes `check` (if any). The one
/// check behind TableReader::number, for values that do not come from a TOML table (a CSV row, a
/// hand-built config): `key` is the full dotted key.
void check_number(const std::string& key, double v, const NumberCheck& check = {});

class TableReader {
 public:
  /// `path` is the dotted prefix used in messages ("" for the root). A null table behaves as empty.
  TableReader(const toml::table* table, std::string path);

  /// Required or defaulted number (integers are accepted as numbers).
  double number(const std::string& key, std::optional<double> fallback, const NumberCheck& check = {});
  std::int64_t integer(const std::string& key, std::optional<std::int64_t> fallback,
                       const NumberCheck& check = {});
  bool boolean(const std::string& key, std::optional<bool> fallback);
  std::string string(const std::string& key, std::optional<std::string> fallback,
                     const std::vector<std::string>& allowed = {});
  /// Every element is checked as number() checks one, its key named with its index ("cpus[1]").
  std::vector<double> number_array(const std::string& key, std::optional<std::vector<double>> fallback,
                                   const NumberCheck& check = {});
  std::vector<std::string> string_array(const std::string& key,
                                        std::optional<std::vector<std::string>> fallback);
  /// A sub-table (nullptr if absent); the key counts as read.
  const toml::table* table(const std::string& key);
  /// An array of tables (empty if absent); the key counts as read.
  std::vector<const toml::table*> table_array(const std::string& key);
  bool has(const std::string& key) const;

  /// Throws ConfigError for the first key that was never read.
  void finish() const;

  /// The values read so far, defaults included, as a table (sub-tables are not included: each
  /// sub-reader has its own resolved(); merge them with put_table()).
  const toml::table& resolved() const { return resolved_; }
  void put_table(const std::string& key, toml::table t) { resolved_.insert_or_assign(key, std::move(t)); }

  const std::string& path() const { return path_; }
  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  /// "KEY = VALUE: reason" as a ConfigError.
  [[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& reason) const;

 private:
  /// The integer or boolean at `key` (T = std::int64_t or bool), or `fallback` when absent; a missing
  /// required key or a value of another type fails with `wrong_type`.
  template <typename T>
  T scalar(const std::string& key, const std::optional<T>& fallback, const char* wrong_type);

  const toml::table* table_;
  std::string path_;
  std::set<std::string> read_;
  toml::table resolved_;
};

/// Parses a TOML file; a missing file or a syntax error is a ConfigError naming the file (and line).
toml::table parse_file(const std::string& file);

/// Formats a double the way it is shown in messages (shortest round-trip form).
std::string format_number(double v);

}  // namespace amb::config
