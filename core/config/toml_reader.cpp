#include "core/config/toml_reader.hpp"

#include <charconv>
#include <cmath>
#include <sstream>

namespace amb::config {

NumberCheck positive() {
  return [](double v) { return v > 0.0 ? std::string() : std::string("must be > 0"); };
}

NumberCheck non_negative() {
  return [](double v) { return v >= 0.0 ? std::string() : std::string("must be >= 0"); };
}

NumberCheck in_range(double lo, double hi, bool lo_open, bool hi_open, const std::string& source) {
  return [=](double v) {
    const bool ok = (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
    if (ok) return std::string();
    return "must be in " + std::string(lo_open ? "(" : "[") + format_number(lo) + ", " + format_number(hi) +
           (hi_open ? ")" : "]") + (source.empty() ? "" : " (" + source + ")");
  };
}

void check_number(const std::string& key, double v, const NumberCheck& check) {
  if (!std::isfinite(v)) throw ConfigError(key + " = " + format_number(v) + ": must be finite");
  if (check) {
    const std::string why = check(v);
    if (!why.empty()) throw ConfigError(key + " = " + format_number(v) + ": " + why);
  }
}

std::string format_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

namespace {
std::string describe(const toml::node& n) {
  std::ostringstream s;
  if (n.is_string()) {
    s << '"' << n.as_string()->get() << '"';
  } else if (n.is_floating_point()) {
    s << format_number(n.as_floating_point()->get());
  } else if (n.is_integer()) {
    s << n.as_integer()->get();
  } else if (n.is_boolean()) {
    s << (n.as_boolean()->get() ? "true" : "false");
  } else if (n.is_table()) {
    s << "a table";
  } else if (n.is_array()) {
    s << "an array";
  } else {
    s << "a value of type " << n.type();
  }
  return s.str();
}
}  // namespace

TableReader::TableReader(const toml::table* table, std::string path)
    : table_(table), path_(std::move(path)) {}

void TableReader::fail(const std::string& key, const std::string& value, const std::string& reason) const {
  throw ConfigError(key_path(key) + " = " + value + ": " + reason);
}

bool TableReader::has(const std::string& key) const { return table_ != nullptr && table_->contains(key); }

double TableReader::number(const std::string& key, std::optional<double> fallback, const NumberCheck& check) {
  read_.insert(key);
  double v = 0.0;
  const toml::node* n = table_ ? table_->get(key) : nullptr;
  if (n == nullptr) {
    if (!fallback) throw ConfigError(key_path(key) + ": required key is missing");
    v = *fallback;
  } else if (n->is_floating_point()) {
    v = n->as_floating_point()->get();
  } else if (n->is_integer()) {
    v = static_cast<double>(n->as_integer()->get());
  } else {
    fail(key, describe(*n), "must be a number");
  }
  check_number(key_path(key), v, check);
  resolved_.insert_or_assign(key, v);
  return v;
}

template <typename T>
T TableReader::scalar(const std::string& key, const std::optional<T>& fallback, const char* wrong_type) {
  read_.insert(key);
  const toml::node* n = table_ ? table_->get(key) : nullptr;
  if (n == nullptr) {
    if (!fallback) throw ConfigError(key_path(key) + ": required key is missing");
    return *fallback;
  }
  if (const auto* v = n->as<T>()) return v->get();
  fail(key, describe(*n), wrong_type);
}

std::int64_t TableReader::integer(const std::string& key, std::optional<std::int64_t> fallback,
                                  const NumberCheck& check) {
  const std::int64_t v = scalar<std::int64_t>(key, fallback, "must be an integer");
  if (check) {
    const std::string why = check(static_cast<double>(v));
    if (!why.empty()) fail(key, std::to_string(v), why);
  }
  resolved_.insert_or_assign(key, v);
  return v;
}

bool TableReader::boolean(const std::string& key, std::optional<bool> fallback) {
  const bool v = scalar<bool>(key, fallback, "must be true or false");
  resolved_.insert_or_assign(key, v);
  return v;
}

std::string TableReader::string(const std::string& key, std::optional<std::string> fallback,
                                const std::vector<std::string>& allowed) {
  read_.insert(key);
  std::string v;
  const toml::node* n = table_ ? table_->get(key) : nullptr;
  if (n == nullptr) {
    if (!fallback) throw ConfigError(key_path(key) + ": required key is missing");
    v = *fallback;
  } else if (n->is_string()) {
    v = n->as_string()->get();
  } else {
    fail(key, describe(*n), "must be a string");
  }
  if (!allowed.empty()) {
    bool ok = false;
    std::string list;
    for (const auto& a : allowed) {
      ok = ok || a == v;
      list += (list.empty() ? "" : ", ") + a;
    }
    if (!ok) fail(key, '"' + v + '"', "must be one of " + list);
  }
  resolved_.insert_or_assign(key, v);
  return v;
}

std::vector<double> TableReader::number_array(const std::string& key,
                                              std::optional<std::vector<double>> fallback,
                                              const NumberCheck& check) {
  read_.insert(key);
  std::vector<double> out;
  const toml::node* n = table_ ? table_->get(key) : nullptr;
  if (n == nullptr) {
    if (!fallback) throw ConfigError(key_path(key) + ": required key is missing");
    out = *fallback;
  } else if (const toml::array* a = n->as_array()) {
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node& e = *a->get(i);
      if (e.is_floating_point()) {
        out.push_back(e.as_floating_point()->get());
      } else if (e.is_integer()) {
        out.push_back(static_cast<double>(e.as_integer()->get()));
      } else {
        fail(key + "[" + std::to_string(i) + "]", describe(e), "must be a number");
      }
    }
  } else {
    fail(key, describe(*n), "must be an array of numbers");
  }
  for (std::size_t i = 0; i < out.size(); ++i)
    check_number(key_path(key) + "[" + std::to_string(i) + "]", out[i], check);
  toml::array ra;
  for (double d : out) ra.push_back(d);
  resolved_.insert_or_assign(key, std::move(ra));
  return out;
}

std::vector<std::string> TableReader::string_array(const std::string& key,
                                                   std::optional<std::vector<std::string>> fallback) {
  read_.insert(key);
  std::vector<std::string> out;
  const toml::node* n = table_ ? table_->get(key) : nullptr;
  if (n == nullptr) {
    if (!fallback) throw ConfigError(key_path(key) + ": required key is missing");
    out = *fallback;
  } else if (const toml::array* a = n->as_array()) {
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node& e = *a->get(i);
      if (!e.is_string()) fail(key + "[" + std::to_string(i) + "]", describe(e), "must be a string");
      out.push_back(e.as_string()->get());
    }
  } else {
    fail(key, describe(*n), "must be an array of strings");
  }
  toml::array ra;
  for (const auto& v : out) ra.push_back(v);
  resolved_.insert_or_assign(key, std::move(ra));
  return out;
}

const toml::table* TableReader::table(const std::string& key) {
  read_.insert(key);
  const toml::node* n = table_ ? table_->get(key) : nullptr;
  if (n == nullptr) return nullptr;
  if (!n->is_table()) fail(key, describe(*n), "must be a table");
  return n->as_table();
}

std::vector<const toml::table*> TableReader::table_array(const std::string& key) {
  read_.insert(key);
  std::vector<const toml::table*> out;
  const toml::node* n = table_ ? table_->get(key) : nullptr;
  if (n == nullptr) return out;
  const toml::array* a = n->as_array();
  if (a == nullptr) fail(key, describe(*n), "must be an array of tables");
  for (std::size_t i = 0; i < a->size(); ++i) {
    if (!a->get(i)->is_table())
      fail(key + "[" + std::to_string(i) + "]", describe(*a->get(i)), "must be a table");
    out.push_back(a->get(i)->as_table());
  }
  return out;
}

void TableReader::finish() const {
  if (table_ == nullptr) return;
  for (const auto& [k, v] : *table_) {
    const std::string key(k.str());
    if (!read_.count(key)) throw ConfigError(key_path(key) + ": unknown key");
  }
}

toml::table parse_file(const std::string& file) {
  try {
    return toml::parse_file(file);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << file;
    if (e.source().begin.line) s << ":" << e.source().begin.line << ":" << e.source().begin.column;
    s << ": " << e.description();
    if (std::string(e.description()).find("open") != std::string::npos) {
      throw ConfigError(file + ": cannot open file");
    }
    throw ConfigError(s.str());
  }
}

}  // namespace amb::config
