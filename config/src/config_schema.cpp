#include "auv/config/config_schema.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "auv/hal/text_file.hpp"

namespace auv::config {

using hal::first_invalid_utf8;
using hal::utf8_error;
namespace {

/// A range end for a message: ostream's default %g (6 digits), "1e+06", "100000".
std::string bound_text(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string shortest(double v, int min_digits) {
  char buf[40];
  for (int digits = min_digits; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) {
      break;
    }
  }
  return buf;
}

std::optional<double> as_number(const toml::node& n) {
  if (const std::optional<double> f = n.value_exact<double>()) {
    return f;
  }
  if (const std::optional<std::int64_t> i = n.value_exact<std::int64_t>()) {
    return static_cast<double>(*i);
  }
  return std::nullopt;
}

/// "" when v is allowed, else "must be ..., got v" (+ the unit after the range).
std::string check(double v, const Range& r, std::string_view unit) {
  if (in_range(v, r)) {
    return {};
  }
  const std::string u = unit.empty() ? "" : " " + std::string(unit);
  if (!std::isfinite(v) && !r.inf_ok) {
    return "must be a finite number, got " + format_number(v);
  }
  Range finite = r;
  finite.inf_ok = false;
  return "must be " + range_text(finite) + u + (r.inf_ok ? " or inf" : "") + ", got " +
         format_number(v);
}

}  // namespace

bool in_range(const double v, const Range& r) {
  if (std::isnan(v)) {
    return false;
  }
  if (std::isinf(v)) {
    return r.inf_ok && v > 0.0;
  }
  return (r.lo_open ? v > r.lo : v >= r.lo) && v <= r.hi;
}

std::string range_text(const Range& r) {
  std::string s;
  if (r.lo == -kNoBound && r.hi == kNoBound) {
    s = "a finite number";
  } else if (r.hi == kNoBound) {
    s = (r.lo_open ? "> " : ">= ") + bound_text(r.lo);
  } else if (r.lo == -kNoBound) {
    s = "<= " + bound_text(r.hi);
  } else {
    s = "in " + std::string(r.lo_open ? "(" : "[") + bound_text(r.lo) + ", " + bound_text(r.hi) +
        "]";
  }
  return r.inf_ok ? s + " or inf" : s;
}

std::string format_number(const double v) {
  if (std::isnan(v)) {
    return "nan";
  }
  if (std::isinf(v)) {
    return v > 0.0 ? "inf" : "-inf";
  }
  return shortest(v, 6);
}

std::string format_toml_float(const double v) {
  if (std::isnan(v)) {
    return "nan";
  }
  if (std::isinf(v)) {
    return v > 0.0 ? "inf" : "-inf";
  }
  std::string s = shortest(v, 15);
  if (s.find_first_of(".eEn") == std::string::npos) {
    s += ".0";
  }
  return s;
}

std::string toml_string(const std::string_view s) {
  std::string out = "\"";
  std::string_view rest = s;
  while (!rest.empty()) {
    const std::size_t bad = first_invalid_utf8(rest);
    const std::string_view good = rest.substr(0, bad);
    for (const char ch : good) {
      const auto u = static_cast<unsigned char>(ch);
      if (ch == '"' || ch == '\\') {
        out += '\\';
        out += ch;
      } else if (u < 0x20U || u == 0x7FU) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04X", u);
        out += buf;
      } else {
        out += ch;
      }
    }
    if (bad == std::string_view::npos) {
      break;
    }
    out += "\\uFFFD";
    rest.remove_prefix(bad + 1);
  }
  return out + "\"";
}

std::string printable(const std::string_view s) {
  std::string out;
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (u >= 0x20U && u < 0x7FU) {
      out += ch;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", u);
      out += buf;
    }
  }
  return out;
}

std::string join(const std::string_view path, const std::string_view key) {
  return path.empty() ? std::string(key) : std::string(path) + "." + std::string(key);
}

namespace detail {

namespace {

/// One number of a row: `v` (nullopt when the value is no number) into `out` when it is within
/// `r`; false with `what` set otherwise (and type_error when it is no number).
bool checked_number(const std::optional<double> v, const Range& r, const std::string_view unit,
                    std::string& what, bool& type_error, double& out) {
  if (!v) {
    type_error = true;
    what = "must be a number";
    return false;
  }
  what = check(*v, r, unit);
  if (!what.empty()) {
    return false;
  }
  out = *v;
  return true;
}

}  // namespace

bool read_numbers(const toml::node& n, std::span<double> out, const bool scalar,
                  const bool broadcast, const Range& r, const std::string_view unit,
                  std::string& index, std::string& what, bool& type_error) {
  type_error = false;
  const std::size_t size = out.size();
  if (scalar) {
    return checked_number(as_number(n), r, unit, what, type_error, out[0]);
  }
  std::array<double, 16> got{};
  const toml::array* a = n.as_array();
  const std::optional<double> single = broadcast ? as_number(n) : std::nullopt;
  if (size > got.size() || (!single && (a == nullptr || a->size() != size))) {
    type_error = true;
    what = "must be an array of " + std::to_string(size) + " numbers" +
           (broadcast ? " or one number for all " + std::to_string(size) : "");
    return false;
  }
  for (std::size_t i = 0; i < size; ++i) {
    const std::optional<double> v = single ? single : as_number((*a)[i]);
    if (!single) {
      index = "[" + std::to_string(i) + "]";
    }
    if (!checked_number(v, r, unit, what, type_error, got[i])) {
      return false;
    }
  }
  index.clear();
  for (std::size_t i = 0; i < size; ++i) {
    out[i] = got[i];
  }
  return true;
}

bool read_integer(const toml::node& n, const std::int64_t lo, const std::int64_t hi,
                  std::int64_t& out, std::string& what, bool& type_error) {
  const std::optional<std::int64_t> i = n.value_exact<std::int64_t>();
  type_error = !i;
  if (!i) {
    what = "must be an integer";
    return false;
  }
  if (*i < lo || *i > hi) {
    what = "must be " +
           (hi == std::numeric_limits<std::int64_t>::max()
                ? "an integer >= " + std::to_string(lo)
                : "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]") +
           ", got " + std::to_string(*i);
    return false;
  }
  out = *i;
  return true;
}

bool read_string(const toml::node& n, std::string& out, std::string& what) {
  const auto* s = n.as_string();
  if (s == nullptr) {
    what = "must be a string";
    return false;
  }
  out = s->get();
  return true;
}

std::string names_text(const std::span<const std::string_view> names,
                       const std::string_view last_joiner) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0) {
      s += i + 1 == names.size() ? std::string(last_joiner) : ", ";
    }
    s += toml_string(names[i]);
  }
  return s;
}

bool read_name_set(const toml::node& n, const std::span<const std::string_view> names,
                   std::span<bool> out, std::string& index, std::string& what) {
  const toml::array* a = n.as_array();
  if (a == nullptr) {
    what = "must be an array of names, each one of " + names_text(names, ", ");
    return false;
  }
  std::array<bool, 16> got{};
  for (std::size_t i = 0; i < a->size(); ++i) {
    const std::optional<std::string_view> s = (*a)[i].value_exact<std::string_view>();
    bool found = false;
    for (std::size_t k = 0; k < names.size() && k < got.size() && s; ++k) {
      if (*s == names[k]) {
        got[k] = true;
        found = true;
      }
    }
    if (!found) {
      index = "[" + std::to_string(i) + "]";
      what = "must be one of " + names_text(names, ", ");
      return false;
    }
  }
  for (std::size_t k = 0; k < out.size() && k < got.size(); ++k) {
    out[k] = got[k];
  }
  return true;
}

std::string numbers_text(const std::span<const double> v, const bool scalar) {
  if (scalar) {
    return format_toml_float(v[0]);
  }
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) {
    s += (i == 0 ? "" : ", ") + format_toml_float(v[i]);
  }
  return s + "]";
}

}  // namespace detail

Reader::Reader(const toml::table& root, const Presence presence, Formatter format)
    : root_(root), presence_(presence), format_(std::move(format)) {}

void Reader::fail(const std::string& key, const Problem problem, const std::string& what) {
  if (!error_.empty()) {
    return;
  }
  const Issue issue{key, problem, what};
  error_ = format_ ? format_(issue) : key + " " + what;
  if (error_.empty()) {
    error_ = key + " " + what;
  }
}

void Reader::defer_missing(const std::string& key) {
  if (missing_key_.empty()) {
    missing_key_ = key;
  }
}

void Reader::finish() {
  if (ok() && !missing_key_.empty()) {
    fail(missing_key_, Problem::kMissing, "is missing");
  }
}

const toml::node* Reader::node(const std::string_view path) const {
  if (path.empty()) {
    return &root_;
  }
  return root_.at_path(path).node();
}

const toml::table* Reader::table(const std::string_view path) {
  if (!ok()) {
    return nullptr;
  }
  const toml::node* n = node(path);
  if (n == nullptr) {
    if (presence_ == Presence::kAll) {
      fail(std::string(path), Problem::kMissing, "is missing");
    }
    return nullptr;
  }
  const toml::table* t = n->as_table();
  if (t == nullptr) {
    fail(std::string(path), Problem::kNotATable, "must be a table");
  }
  return t;
}

void Reader::only(const std::string_view path, const std::initializer_list<std::string_view> keys) {
  const toml::node* n = ok() ? node(path) : nullptr;
  const toml::table* t = n == nullptr ? nullptr : n->as_table();
  if (t == nullptr) {
    return;
  }
  for (const auto& [k, v] : *t) {
    bool known = false;
    for (const std::string_view key : keys) {
      known = known || key == k.str();
    }
    if (!known) {
      fail(join(path, k.str()), Problem::kUnknownKey, "is not a known field");
      return;
    }
  }
}

namespace {

/// Where and why toml++ refused a document.
struct SyntaxError {
  std::size_t line = 0;
  std::size_t column = 0;
  std::string description;
};

/// Parses `text` (valid UTF-8: toml++ 3.3.0 must never see any other) into `root`; the syntax
/// error when it is no TOML document.
std::optional<SyntaxError> parse_utf8(std::string_view text, toml::table& root) {
  try {
    root = toml::parse(text);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    return SyntaxError{where.line, where.column, std::string(e.description())};
  }
  return std::nullopt;
}

}  // namespace

bool parse_document(std::string_view text, toml::table& root, std::string& what) {
  if (std::string bad = utf8_error(text); !bad.empty()) {
    what = std::move(bad);
    return false;
  }
  if (const std::optional<SyntaxError> e = parse_utf8(text, root)) {
    what = "TOML syntax error at line " + std::to_string(e->line) + ", column " +
           std::to_string(e->column) + ": " + e->description;
    return false;
  }
  return true;
}

bool parse_named_document(std::string_view text, const std::string& source, toml::table& root,
                          std::string& what) {
  if (const std::string bad = utf8_error(text); !bad.empty()) {
    what = source + ": " + bad;
    return false;
  }
  if (const std::optional<SyntaxError> e = parse_utf8(text, root)) {
    what = source + ":" + std::to_string(e->line) + ":" + std::to_string(e->column) +
           ": TOML syntax error: " + e->description;
    return false;
  }
  return true;
}

std::string apply_assignment(toml::table& root, const std::string& assignment,
                             std::string& key_out) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    return "--set '" + assignment + "': expected key=value, e.g. gains.mu1=1.5";
  }
  const std::string key = assignment.substr(0, eq);
  const std::string value_text = assignment.substr(eq + 1);
  key_out = key;

  toml::table value_holder;
  try {
    value_holder = toml::parse("v = " + value_text);
  } catch (const toml::parse_error&) {
    // Not a TOML value: a bare word is a string (e.g. trajectory.kind=spiral).
    value_holder = toml::table{};
    value_holder.insert("v", value_text);
  }
  toml::node* value = value_holder.get("v");
  if (value == nullptr || value_text.empty()) {
    return "--set '" + assignment + "': empty value";
  }

  toml::table* t = &root;
  std::size_t start = 0;
  for (;;) {
    const std::size_t dot = key.find('.', start);
    const std::string part =
        key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) {
      return "--set '" + assignment + "': empty component in key '" + key + "'";
    }
    if (dot == std::string::npos) {
      t->insert_or_assign(part, std::move(*value));
      return {};
    }
    toml::node* next = t->get(part);
    if (next == nullptr) {
      t->insert(part, toml::table{});
      next = t->get(part);
    }
    if (!next->is_table()) {
      return "--set '" + assignment + "': '" + key.substr(0, dot) + "' is not a table";
    }
    t = next->as_table();
    start = dot + 1;
  }
}

bool override_document(std::string_view text, const std::vector<std::string>& assignments,
                       std::string& out, std::string& what) {
  toml::table root;
  if (!parse_document(text, root, what)) {
    return false;
  }
  for (const std::string& a : assignments) {
    if (std::string bad = utf8_error(a); !bad.empty()) {
      what = "--set: " + bad + " of '" + printable(a) + "'";
      return false;
    }
    std::string key;
    if (std::string err = apply_assignment(root, a, key); !err.empty()) {
      what = std::move(err);
      return false;
    }
  }
  std::ostringstream os;
  os << toml::toml_formatter(root, toml::format_flags::none);
  out = os.str();
  return true;
}

}  // namespace auv::config
