// One schema-driven layer for the project's TOML files (auv-fw config, scenario files, the
// simulator node config): a table of Field rows per struct names each key, its unit, its allowed
// values and whether it may be left out, and points at the struct member. Reader reads a parsed
// toml::table through such tables (unknown keys, wrong types and out-of-range values stop it with
// the key's full dotted name, the value and the allowed range; the first error wins) and write()
// prints the same rows back as TOML, so a written file re-reads to the same struct.
// Start-up and tool code only: allocates, never on a real-time path. Library auv_config
// (built with exceptions, like every toml++ user; auv_hal itself is -fno-exceptions).
#pragma once

#include <toml++/toml.h>

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace auv::config {

inline constexpr double kInf = std::numeric_limits<double>::infinity();
/// A Range end that is no bound (the largest finite double).
inline constexpr double kNoBound = std::numeric_limits<double>::max();

/// Allowed values of a number: finite and in [lo, hi] ((lo, hi] with lo_open); +inf as well with
/// inf_ok (the "no limit" value of a limit). NaN and -inf never.
struct Range {
  double lo = -kNoBound;
  double hi = kNoBound;
  bool lo_open = false;
  bool inf_ok = false;
};
constexpr Range closed(double lo, double hi) {
  return Range{lo, hi, false, false};
}
constexpr Range open_lo(double lo, double hi) {
  return Range{lo, hi, true, false};
}
constexpr Range or_inf(Range r) {
  r.inf_ok = true;
  return r;
}

bool in_range(double v, const Range& r);
/// "in [1, 1000]", "in (0, 1e+06]", "> 0", ">= 0", "a finite number"; " or inf" with inf_ok.
std::string range_text(const Range& r);

/// A number for a message: %g with the fewest significant digits from 6 to 17 that read back as
/// `v` ("1e+300", "0.05", "nan", "-inf").
std::string format_number(double v);
/// A number as a TOML float: the fewest significant digits from 15 to 17 that read back as `v`,
/// ".0" added to an integral value, "inf", "-inf", "nan". The one formatter of scenario files
/// and sweep case values.
std::string format_toml_float(double v);
/// A TOML basic string that reads back as `s`: quote and backslash escaped, control characters
/// as \uXXXX, every byte that is not part of valid UTF-8 replaced by U+FFFD.
std::string toml_string(std::string_view s);
/// `s` for an error message: bytes outside printable ASCII as \xHH.
std::string printable(std::string_view s);

/// Parses a whole TOML document: refuses invalid UTF-8 first (toml++ 3.3.0 must never see it,
/// auv/hal/text_file.hpp), then parses. On failure returns false and sets `what` to
/// "invalid UTF-8 at byte offset N" or "TOML syntax error at line L, column C: <description>";
/// the caller prefixes its file's name or "config:".
bool parse_document(std::string_view text, toml::table& root, std::string& what);
/// parse_document() for a named source (a scenario or sweep file): on failure `what` is
/// "<source>: invalid UTF-8 at byte offset N" or "<source>:L:C: TOML syntax error: <description>"
/// (file:line:column, the place as a compiler names it).
bool parse_named_document(std::string_view text, const std::string& source, toml::table& root,
                          std::string& what);

/// Applies one "key=value" assignment (a --set) to `root`: the dotted key names the table path
/// (missing tables are created, so the reader then names an unknown key or section), the value is
/// TOML value text or else a bare word taken as a string (trajectory.kind=spiral). Returns an
/// empty string or the error ("--set 'x': expected key=value, ...", "'a.b' is not a table");
/// `key_out` is the dotted key. Checks nothing about the key itself: the schema reader does.
std::string apply_assignment(toml::table& root, const std::string& assignment,
                             std::string& key_out);

/// `text` with the assignments applied in order, printed back as a TOML document (for readers
/// that take text, e.g. a config parser whose schema must then check the overridden keys).
/// false with `what` (parse_document's wording, or apply_assignment's) on any problem.
bool override_document(std::string_view text, const std::vector<std::string>& assignments,
                       std::string& out, std::string& what);

enum class Kind : std::uint8_t {
  kNumber,   ///< one double
  kNumbers,  ///< a fixed-length array of doubles (span size), each in the range
  kInteger,  ///< an integer in [int_lo, int_hi]
  kBool,
  kString,
  kName,     ///< a string from `names` (an enum)
  kNameSet,  ///< an array of strings from `names`, as one flag per name
  kCustom,   ///< read_custom / write_custom
  kRenamed,  ///< an old key: present = an error naming its replacement (`doc`)
};

/// kRequired: the key must be given. kDefault: a missing key keeps the struct's value (unless the
/// Reader is in Presence::kAll, where every key of a table is required).
enum class Need : std::uint8_t { kDefault, kRequired };

template <class T>
struct Field {
  using Numbers = std::span<double> (*)(T&);
  using GetInt = std::int64_t (*)(const T&);
  using SetInt = void (*)(T&, std::int64_t);
  using Bool = bool& (*)(T&);
  using String = std::string& (*)(T&);
  using GetName = std::string_view (*)(const T&);
  using SetName = bool (*)(T&, std::string_view);
  using Flags = std::span<bool> (*)(T&);
  /// "" when accepted (and stored), else the message after the key, e.g. "must be ...".
  using ReadCustom = std::string (*)(const toml::node&, T&);
  /// The TOML value text; nullptr: the field is not written.
  using WriteCustom = std::string (*)(const T&);

  std::string_view key;
  /// Unit shown after the range in messages and in the docs; empty when the key's name carries
  /// it (period_ms) or the value has none.
  std::string_view unit;
  Kind kind = Kind::kNumber;
  Need need = Need::kDefault;
  Range range{};
  bool broadcast = false;  ///< kNumbers: one number sets every element
  Numbers numbers = nullptr;
  std::int64_t int_lo = 0;
  std::int64_t int_hi = 0;
  GetInt get_int = nullptr;
  SetInt set_int = nullptr;
  Bool boolean = nullptr;
  String string = nullptr;
  std::span<const std::string_view> names{};
  GetName get_name = nullptr;
  SetName set_name = nullptr;
  Flags flags = nullptr;
  ReadCustom read_custom = nullptr;
  WriteCustom write_custom = nullptr;
  std::string_view doc;  ///< kCustom: what the value is; kRenamed: the new key and its unit

  static constexpr Field number(std::string_view key, std::string_view unit, const Range& r,
                                Numbers get, Need need = Need::kDefault) {
    Field f;
    f.key = key;
    f.unit = unit;
    f.kind = Kind::kNumber;
    f.need = need;
    f.range = r;
    f.numbers = get;
    return f;
  }
  static constexpr Field array(std::string_view key, std::string_view unit, const Range& r,
                               Numbers get, bool broadcast, Need need = Need::kDefault) {
    Field f = number(key, unit, r, get, need);
    f.kind = Kind::kNumbers;
    f.broadcast = broadcast;
    return f;
  }
  static constexpr Field integer(std::string_view key, std::int64_t lo, std::int64_t hi, GetInt get,
                                 SetInt set, Need need = Need::kDefault) {
    Field f;
    f.key = key;
    f.kind = Kind::kInteger;
    f.need = need;
    f.int_lo = lo;
    f.int_hi = hi;
    f.get_int = get;
    f.set_int = set;
    return f;
  }
  static constexpr Field flag(std::string_view key, Bool get, Need need = Need::kDefault) {
    Field f;
    f.key = key;
    f.kind = Kind::kBool;
    f.need = need;
    f.boolean = get;
    return f;
  }
  static constexpr Field text(std::string_view key, String get, Need need = Need::kDefault) {
    Field f;
    f.key = key;
    f.kind = Kind::kString;
    f.need = need;
    f.string = get;
    return f;
  }
  static constexpr Field name(std::string_view key, std::span<const std::string_view> names,
                              GetName get, SetName set, Need need = Need::kDefault) {
    Field f;
    f.key = key;
    f.kind = Kind::kName;
    f.need = need;
    f.names = names;
    f.get_name = get;
    f.set_name = set;
    return f;
  }
  static constexpr Field name_set(std::string_view key, std::span<const std::string_view> names,
                                  Flags get, Need need = Need::kDefault) {
    Field f;
    f.key = key;
    f.kind = Kind::kNameSet;
    f.need = need;
    f.names = names;
    f.flags = get;
    return f;
  }
  static constexpr Field custom(std::string_view key, std::string_view doc, ReadCustom read,
                                WriteCustom write, Need need = Need::kDefault) {
    Field f;
    f.key = key;
    f.kind = Kind::kCustom;
    f.need = need;
    f.doc = doc;
    f.read_custom = read;
    f.write_custom = write;
    return f;
  }
  static constexpr Field renamed(std::string_view old_key, std::string_view new_key_and_unit) {
    Field f;
    f.key = old_key;
    f.kind = Kind::kRenamed;
    f.doc = new_key_and_unit;
    return f;
  }
};

/// A span over one double, for a kNumber accessor: [](Foo& f) { return one(f.x_m); }.
inline std::span<double> one(double& v) {
  return {&v, 1};
}

/// What went wrong, for the reader's own wording (Reader's Formatter).
enum class Problem : std::uint8_t {
  kUnknownKey,  ///< what = "is not a known field"
  kMissing,     ///< what = "is missing"
  kNotATable,   ///< what = "must be a table"
  kWrongType,   ///< what = "must be a number", "must be an array of 4 numbers", ...
  kOutOfRange,  ///< what = "must be in [1, 1000], got 0", "must be \"a\" or \"b\", got \"c\""
  kRenamed,     ///< what = "is no longer read: renamed to ..."
  kInvalid,     ///< a custom or cross-field check
};
struct Issue {
  std::string key;  ///< full dotted name, "thrusters[3].max_thrust_n", "gate_nis[1]"
  Problem problem = Problem::kInvalid;
  std::string what;
};
/// The whole error message for an issue. The default: key + " " + what.
using Formatter = std::function<std::string(const Issue&)>;

/// kDeclared: a missing table reads as all defaults, a missing key keeps its default unless the
/// field is Need::kRequired (scenario files). kAll: every table and key must be given (auv-fw
/// config, node config: complete files).
enum class Presence : std::uint8_t { kDeclared, kAll };

/// Dotted name: join("a.b", "c") = "a.b.c", join("", "c") = "c".
std::string join(std::string_view path, std::string_view key);

namespace detail {
// Per-kind readers: false with `what` set on a refused value; `out` untouched then.
bool read_numbers(const toml::node& n, std::span<double> out, bool scalar, bool broadcast,
                  const Range& r, std::string_view unit, std::string& index, std::string& what,
                  bool& type_error);
bool read_integer(const toml::node& n, std::int64_t lo, std::int64_t hi, std::int64_t& out,
                  std::string& what, bool& type_error);
bool read_string(const toml::node& n, std::string& out, std::string& what);
std::string names_text(std::span<const std::string_view> names, std::string_view last_joiner);
bool read_name_set(const toml::node& n, std::span<const std::string_view> names,
                   std::span<bool> out, std::string& index, std::string& what);
std::string numbers_text(std::span<const double> v, bool scalar);
}  // namespace detail

class Reader {
 public:
  Reader(const toml::table& root, Presence presence, Formatter format = {});

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  Presence presence() const { return presence_; }

  /// Records the first error; later calls are no-ops.
  void fail(const std::string& key, Problem problem, const std::string& what);
  void fail(const std::string& key, const std::string& what) { fail(key, Problem::kInvalid, what); }

  /// kDeclared: a missing Need::kRequired key is reported only once everything else was read
  /// without error (a file with a bad value and a missing key names the bad value); finish()
  /// reports it. Call it after the last read.
  void finish();

  /// The table at dotted `path` ("" = the root). nullptr when absent (an error in kAll) or not a
  /// table (an error) or after an error.
  const toml::table* table(std::string_view path);
  /// The node at dotted `path`, nullptr when absent.
  const toml::node* node(std::string_view path) const;

  /// Refuses any key of the table at `path` that is not in `keys`.
  void only(std::string_view path, std::initializer_list<std::string_view> keys);

  /// Reads the table at dotted `path` into `obj` through the rows of `lists` (one table may be
  /// described by several lists, e.g. a shared one and an application's own). Keys of the table
  /// that are no row and not in `children` (sub-tables the caller reads itself) are unknown.
  template <class T>
  void read(std::string_view path, T& obj,
            std::initializer_list<std::span<const Field<std::type_identity_t<T>>>> lists,
            std::initializer_list<std::string_view> children = {}) {
    read_table(table(path), std::string(path), obj, lists, children);
  }

  /// The rows of `lists` only, with no unknown-key check: for a table described by rows of two
  /// structs, whose other read() names these rows' keys as `children`.
  template <class T>
  void read_rows(std::string_view path, T& obj,
                 std::initializer_list<std::span<const Field<std::type_identity_t<T>>>> lists) {
    const toml::table* t =
        ok() ? node(path) == nullptr ? nullptr : node(path)->as_table() : nullptr;
    for (const std::span<const Field<T>> list : lists) {
      for (const Field<T>& f : list) {
        if (ok()) {
          read_field(t, std::string(path), f, obj);
        }
      }
    }
  }

  /// Same for a table found by the caller (e.g. one element of an array of tables); `t` nullptr
  /// reads nothing and reports nothing.
  template <class T>
  void read_table(const toml::table* t, const std::string& path, T& obj,
                  std::initializer_list<std::span<const Field<std::type_identity_t<T>>>> lists,
                  std::initializer_list<std::string_view> children = {}) {
    if (!ok()) {
      return;
    }
    if (t != nullptr) {
      for (const auto& [k, v] : *t) {
        bool known = false;
        for (const std::span<const Field<T>> list : lists) {
          for (const Field<T>& f : list) {
            known = known || f.key == k.str();
          }
        }
        for (const std::string_view c : children) {
          known = known || c == k.str();
        }
        if (!known) {
          fail(join(path, k.str()), Problem::kUnknownKey, "is not a known field");
          return;
        }
      }
    }
    for (const std::span<const Field<T>> list : lists) {
      for (const Field<T>& f : list) {
        read_field(t, path, f, obj);
        if (!ok()) {
          return;
        }
      }
    }
  }

 private:
  /// Reads row `f` of table `t` (nullptr: the table is absent) at `path` into `obj`; an absent
  /// key is reported by report_absent(), a present one read by read_value().
  template <class T>
  void read_field(const toml::table* t, const std::string& path, const Field<T>& f, T& obj) {
    const std::string key = join(path, f.key);
    const toml::node* n = t == nullptr ? nullptr : t->get(f.key);
    if (n == nullptr) {
      report_absent(key, f);
    } else {
      read_value(*n, key, f, obj);
    }
  }

  /// Row `f`'s key `key` is absent: an error at once under Presence::kAll, the first
  /// Need::kRequired one kept for later under kDeclared; a kRenamed row is never missing.
  template <class T>
  void report_absent(const std::string& key, const Field<T>& f) {
    if (f.kind == Kind::kRenamed) {
      return;
    }
    if (presence_ == Presence::kAll) {
      fail(key, Problem::kMissing, "is missing");
    } else if (f.need == Need::kRequired) {
      defer_missing(key);
    }
  }

  /// Reads the value `n` of row `f` (its key `key`) into `obj` by the row's kind; a value of the
  /// wrong type, out of range or refused by the row's reader fails naming `key` (and the element's
  /// index for lists).
  template <class T>
  void read_value(const toml::node& n, const std::string& key, const Field<T>& f, T& obj) {
    std::string what;
    std::string index;
    bool type_error = false;
    switch (f.kind) {
      case Kind::kNumber:
      case Kind::kNumbers:
        if (!detail::read_numbers(n, f.numbers(obj), f.kind == Kind::kNumber, f.broadcast, f.range,
                                  f.unit, index, what, type_error)) {
          fail(key + index, type_error ? Problem::kWrongType : Problem::kOutOfRange, what);
        }
        return;
      case Kind::kInteger: {
        std::int64_t v = 0;
        if (!detail::read_integer(n, f.int_lo, f.int_hi, v, what, type_error)) {
          fail(key, type_error ? Problem::kWrongType : Problem::kOutOfRange, what);
        } else {
          f.set_int(obj, v);
        }
        return;
      }
      case Kind::kBool:
        if (const std::optional<bool> b = n.value_exact<bool>()) {
          f.boolean(obj) = *b;
        } else {
          fail(key, Problem::kWrongType, "must be true or false");
        }
        return;
      case Kind::kString:
        if (!detail::read_string(n, f.string(obj), what)) {
          fail(key, Problem::kWrongType, what);
        }
        return;
      case Kind::kName:
        read_name(n, key, f, obj);
        return;
      case Kind::kNameSet:
        if (!detail::read_name_set(n, f.names, f.flags(obj), index, what)) {
          fail(key + index, index.empty() ? Problem::kWrongType : Problem::kOutOfRange, what);
        }
        return;
      case Kind::kCustom:
        what = f.read_custom(n, obj);
        if (!what.empty()) {
          fail(key, Problem::kInvalid, what);
        }
        return;
      case Kind::kRenamed:
        fail(key, Problem::kRenamed, "is no longer read: renamed to " + std::string(f.doc));
        return;
    }
  }

  /// A Kind::kName row: `n` must be a string and one of the row's names (set_name() accepts it);
  /// otherwise fails naming `key` and listing the names.
  template <class T>
  void read_name(const toml::node& n, const std::string& key, const Field<T>& f, T& obj) {
    std::string s;
    std::string what;
    if (!detail::read_string(n, s, what)) {
      fail(key, Problem::kWrongType, what);
    } else if (!f.set_name(obj, s)) {
      fail(key, Problem::kOutOfRange,
           "must be " + detail::names_text(f.names, " or ") + ", got " + toml_string(printable(s)));
    }
  }

  void defer_missing(const std::string& key);

  const toml::table& root_;
  Presence presence_;
  std::string missing_key_;  ///< the first Need::kRequired key found missing (kDeclared)
  Formatter format_;
  std::string error_;
};

/// Appends "key = value\n" for every row of `fields` (kRenamed rows and kCustom rows without
/// write_custom are skipped), in row order: the text Reader::read() reads back to `obj`.
template <class T>
void write(std::string& out, std::span<const Field<T>> fields, const T& obj) {
  // The accessors take T& so one row serves reading and writing; nothing is modified here.
  T& o = const_cast<T&>(obj);
  for (const Field<T>& f : fields) {
    std::string v;
    switch (f.kind) {
      case Kind::kNumber:
      case Kind::kNumbers:
        v = detail::numbers_text(f.numbers(o), f.kind == Kind::kNumber);
        break;
      case Kind::kInteger:
        v = std::to_string(f.get_int(obj));
        break;
      case Kind::kBool:
        v = f.boolean(o) ? "true" : "false";
        break;
      case Kind::kString:
        v = toml_string(f.string(o));
        break;
      case Kind::kName:
        v = toml_string(f.get_name(obj));
        break;
      case Kind::kNameSet: {
        const std::span<bool> flags = f.flags(o);
        v = "[";
        for (std::size_t i = 0; i < flags.size() && i < f.names.size(); ++i) {
          if (flags[i]) {
            v += (v.size() > 1 ? ", " : "") + toml_string(f.names[i]);
          }
        }
        v += "]";
        break;
      }
      case Kind::kCustom:
        if (f.write_custom == nullptr) {
          continue;
        }
        v = f.write_custom(obj);
        break;
      case Kind::kRenamed:
        continue;
    }
    out += std::string(f.key) + " = " + v + "\n";
  }
}

}  // namespace auv::config
