// The schema-driven config layer (auv/config/config_schema.hpp) on a struct of its own, and the
// shared controller/vehicle/trajectory tables (auv/vehicle/controller_schema.hpp): ranges, inf,
// required and default keys, unknown keys, wrong types, names, renamed keys, and write() ->
// Reader round trips.
#include "auv/config/config_schema.hpp"

#include <gtest/gtest.h>

#include <array>
#include <string>
#include <vector>

#include "auv/hal/text_file.hpp"
#include "auv/vehicle/controller_schema.hpp"

namespace {

namespace cfg = auv::config;
using cfg::closed;
using cfg::Need;
using cfg::one;
using cfg::open_lo;
using cfg::or_inf;

enum class Colour : std::uint8_t { kRed, kBlue };

struct Inner {
  double gain = 2.0;
};

struct Sample {
  double period_ms = 50.0;
  double limit_n = 1.0;
  std::array<double, 3> v{1.0, 2.0, 3.0};
  std::int64_t count = 3;
  bool on = true;
  std::string label = "x";
  Colour colour = Colour::kRed;
  std::array<bool, 3> picks{};
  int odd = 1;
  Inner inner{};
};

constexpr std::array<std::string_view, 2> kColours{"red", "blue"};
constexpr std::array<std::string_view, 3> kPicks{"a", "b", "c"};
using F = cfg::Field<Sample>;
constexpr std::array<F, 10> kFields{
    F::number(
        "period_ms", "", closed(1.0, 1000.0), [](auto& s) { return one(s.period_ms); },
        Need::kRequired),
    F::number("limit", "N", or_inf(closed(0.0, 100.0)), [](auto& s) { return one(s.limit_n); }),
    F::array(
        "v", "m", open_lo(0.0, 10.0), [](auto& s) { return std::span<double>(s.v); }, true),
    F::integer(
        "count", 1, 9, [](const Sample& s) { return s.count; },
        [](Sample& s, std::int64_t c) { s.count = c; }),
    F::flag("on", [](Sample& s) -> bool& { return s.on; }),
    F::text("label", [](Sample& s) -> std::string& { return s.label; }),
    F::name(
        "colour", kColours,
        [](const Sample& s) { return kColours[s.colour == Colour::kBlue ? 1 : 0]; },
        [](Sample& s, std::string_view n) {
          if (n != "red" && n != "blue") {
            return false;
          }
          s.colour = n == "red" ? Colour::kRed : Colour::kBlue;
          return true;
        }),
    F::name_set("picks", kPicks, [](Sample& s) { return std::span<bool>(s.picks); }),
    F::custom(
        "odd", "an odd integer",
        [](const toml::node& n, Sample& s) -> std::string {
          const std::optional<std::int64_t> i = n.value_exact<std::int64_t>();
          if (!i || *i % 2 == 0) {
            return "must be an odd integer";
          }
          s.odd = static_cast<int>(*i);
          return {};
        },
        [](const Sample& s) { return std::to_string(s.odd); }),
    F::renamed("period_s", "period_ms, in ms"),
};
using IF = cfg::Field<Inner>;
constexpr std::array<IF, 1> kInner{
    IF::number("gain", "", open_lo(0.0, 5.0), [](auto& i) { return one(i.gain); })};

/// Reads `text` as [s] with [s.inner]; the error ("" when accepted) with the default wording.
std::string read(const std::string& text, Sample& s,
                 cfg::Presence presence = cfg::Presence::kDeclared) {
  const toml::table root = toml::parse(text);
  cfg::Reader r(root, presence);
  r.only("", {"s"});
  r.read("s", s, {kFields}, {"inner"});
  r.read("s.inner", s.inner, {kInner});
  r.finish();
  return r.error();
}

std::string error_for(const std::string& body) {
  Sample s;
  return read("[s]\nperiod_ms = 20.0\n" + body, s);
}

TEST(ConfigSchema, ValuesAreReadAndDefaultsKept) {
  Sample s;
  ASSERT_EQ(read("[s]\nperiod_ms = 20\nv = [1.5, 2.5, 3.5]\ncolour = \"blue\"\npicks = [\"c\"]\n"
                 "[s.inner]\ngain = 4.0\n",
                 s),
            "");
  EXPECT_EQ(s.period_ms, 20.0);  // an integer is a number
  EXPECT_EQ(s.v, (std::array<double, 3>{1.5, 2.5, 3.5}));
  EXPECT_EQ(s.colour, Colour::kBlue);
  EXPECT_EQ(s.picks, (std::array<bool, 3>{false, false, true}));
  EXPECT_EQ(s.inner.gain, 4.0);
  EXPECT_EQ(s.limit_n, 1.0);  // not given: the default
  EXPECT_EQ(s.label, "x");
}

TEST(ConfigSchema, RangesNameTheKeyTheValueAndTheInterval) {
  EXPECT_EQ(error_for("[s.inner]\ngain = 0.0\n"), "s.inner.gain must be in (0, 5], got 0");
  EXPECT_EQ(error_for("limit = 100.5\n"), "s.limit must be in [0, 100] N or inf, got 100.5");
  // A value is printed with the digits that tell it from the bound.
  EXPECT_EQ(error_for("limit = 100.0000001\n"),
            "s.limit must be in [0, 100] N or inf, got 100.0000001");
  EXPECT_EQ(error_for("v = [1.0, 11.0, 2.0]\n"), "s.v[1] must be in (0, 10] m, got 11");
  EXPECT_EQ(error_for("count = 10\n"), "s.count must be in [1, 9], got 10");
  Sample s;
  EXPECT_EQ(read("[s]\nperiod_ms = 1e300\n", s), "s.period_ms must be in [1, 1000], got 1e+300");
  EXPECT_EQ(s.period_ms, 50.0);  // a refused value is not stored
}

TEST(ConfigSchema, InfinityOnlyWhereAllowed) {
  Sample s;
  EXPECT_EQ(read("[s]\nperiod_ms = 20.0\nlimit = inf\n", s), "");
  EXPECT_EQ(s.limit_n, cfg::kInf);
  EXPECT_EQ(error_for("limit = -inf\n"), "s.limit must be in [0, 100] N or inf, got -inf");
  EXPECT_EQ(error_for("limit = nan\n"), "s.limit must be in [0, 100] N or inf, got nan");
  EXPECT_EQ(error_for("[s.inner]\ngain = inf\n"), "s.inner.gain must be a finite number, got inf");
}

TEST(ConfigSchema, RequiredAndPresence) {
  Sample s;
  EXPECT_EQ(read("[s]\nlimit = 2.0\n", s), "s.period_ms is missing");
  EXPECT_EQ(read("", s), "s.period_ms is missing");  // a missing table holds required keys too
  // A bad value is named before a missing required key.
  EXPECT_EQ(read("[s]\nlimit = -2.0\n", s), "s.limit must be in [0, 100] N or inf, got -2");
  // kAll: every key of every table is required.
  EXPECT_EQ(read("[s]\nperiod_ms = 20.0\n", s, cfg::Presence::kAll), "s.limit is missing");
}

TEST(ConfigSchema, UnknownKeysAndTablesAreRefused) {
  EXPECT_EQ(error_for("colour_name = \"red\"\n"), "s.colour_name is not a known field");
  EXPECT_EQ(error_for("[s.inner]\ngain = 1.0\nextra = 2\n"), "s.inner.extra is not a known field");
  Sample s;
  EXPECT_EQ(read("t = 1\n", s), "t is not a known field");
  EXPECT_EQ(read("s = 1\n", s), "s must be a table");
}

TEST(ConfigSchema, WrongTypesAreRefused) {
  EXPECT_EQ(error_for("limit = \"2\"\n"), "s.limit must be a number");
  EXPECT_EQ(error_for("v = [1.0, 2.0]\n"),
            "s.v must be an array of 3 numbers or one number for all 3");
  EXPECT_EQ(error_for("v = [1.0, true, 2.0]\n"), "s.v[1] must be a number");
  EXPECT_EQ(error_for("count = 2.0\n"), "s.count must be an integer");
  EXPECT_EQ(error_for("on = 1\n"), "s.on must be true or false");
  EXPECT_EQ(error_for("label = 3\n"), "s.label must be a string");
  EXPECT_EQ(error_for("odd = 4\n"), "s.odd must be an odd integer");
}

TEST(ConfigSchema, NamesAreChecked) {
  EXPECT_EQ(error_for("colour = \"green\"\n"),
            "s.colour must be \"red\" or \"blue\", got \"green\"");
  EXPECT_EQ(error_for("picks = [\"a\", \"d\"]\n"), "s.picks[1] must be one of \"a\", \"b\", \"c\"");
}

TEST(ConfigSchema, RenamedKeyGivesItsNewName) {
  EXPECT_EQ(error_for("period_s = 0.02\n"),
            "s.period_s is no longer read: renamed to period_ms, in ms");
}

TEST(ConfigSchema, ABroadcastNumberFillsAnArray) {
  Sample s;
  ASSERT_EQ(read("[s]\nperiod_ms = 20.0\nv = 4.0\n", s), "");
  EXPECT_EQ(s.v, (std::array<double, 3>{4.0, 4.0, 4.0}));
}

TEST(ConfigSchema, TheFormatterWordsTheMessage) {
  const toml::table root = toml::parse("[s]\nperiod_ms = 0.0\n");
  cfg::Reader r(root, cfg::Presence::kDeclared, [](const cfg::Issue& i) {
    return "file.toml: key '" + i.key + "': " + i.what +
           (i.problem == cfg::Problem::kOutOfRange ? " (range)" : "");
  });
  Sample s;
  r.read("s", s, {kFields});
  EXPECT_EQ(r.error(), "file.toml: key 's.period_ms': must be in [1, 1000], got 0 (range)");
}

// write() prints every row so that reading the text gives the struct back, bit for bit.
TEST(ConfigSchema, WrittenTextReadsBackToTheSameStruct) {
  Sample a;
  a.period_ms = 10.0 / 3.0;  // 17 significant digits
  a.limit_n = cfg::kInf;
  a.v = {1e-9, 9.999999999, 3.0};
  a.count = 7;
  a.on = false;
  a.label = "quote \" and \x01 control";
  a.colour = Colour::kBlue;
  a.picks = {true, false, true};
  a.odd = -3;
  a.inner.gain = 1.0 / 3.0;
  std::string text = "[s]\n";
  cfg::write(text, std::span<const F>(kFields), a);
  text += "[s.inner]\n";
  cfg::write(text, std::span<const IF>(kInner), a.inner);
  Sample b;
  b.period_ms = 1.0;
  ASSERT_EQ(read(text, b, cfg::Presence::kAll), "") << text;
  EXPECT_EQ(b.period_ms, a.period_ms);
  EXPECT_EQ(b.limit_n, a.limit_n);
  EXPECT_EQ(b.v, a.v);
  EXPECT_EQ(b.count, a.count);
  EXPECT_EQ(b.on, a.on);
  EXPECT_EQ(b.label, a.label);
  EXPECT_EQ(b.colour, a.colour);
  EXPECT_EQ(b.picks, a.picks);
  EXPECT_EQ(b.odd, a.odd);
  EXPECT_EQ(b.inner.gain, a.inner.gain);
  EXPECT_EQ(text.find("period_s ="), std::string::npos);  // a renamed key is never written
}

TEST(ConfigSchema, TomlFloatIsShortestRoundTrip) {
  EXPECT_EQ(cfg::format_toml_float(0.05), "0.05");
  EXPECT_EQ(cfg::format_toml_float(2.0), "2.0");
  EXPECT_EQ(cfg::format_toml_float(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(cfg::format_toml_float(-cfg::kInf), "-inf");
  EXPECT_EQ(cfg::format_number(1e6), "1e+06");
  EXPECT_EQ(cfg::format_number(0.1 + 0.2), "0.30000000000000004");
}

// The shared controller table: one rule set for auv-fw's [controller] and a scenario's [gains].
TEST(ControllerSchema, OneRuleSetForBothFiles) {
  auv::control::ControllerConfig c;
  std::string text;
  auv::vehicle::write_controller(text, "gains", c, true);
  const auto read_gains = [](const std::string& t, auv::control::ControllerConfig& out) {
    const toml::table root = toml::parse(t);
    cfg::Reader r(root, cfg::Presence::kAll);
    auv::vehicle::read_controller(r, "gains", out, true);
    return r.error();
  };
  auv::control::ControllerConfig back;
  back.delta.setZero();
  back.tde_delay_s = 1.0;
  back.kind = auv::control::ControllerKind::kPid;
  ASSERT_EQ(read_gains(text, back), "") << text;
  EXPECT_EQ(back.delta, c.delta);
  EXPECT_EQ(back.tde_delay_s, c.tde_delay_s);
  EXPECT_EQ(back.kind, c.kind);
  EXPECT_EQ(back.tdc.kp, c.tdc.kp);
  EXPECT_EQ(back.pid.integral_limit, c.pid.integral_limit);
  // Delta in [0, 1] (eq 46 weights the estimate; 1 = full TDE); force_limit inf = no limit.
  const auto with = [&text](const std::string& from, const std::string& to) {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  EXPECT_EQ(read_gains(with("delta = [0.2,", "delta = [1.5,"), back),
            "gains.delta[0] must be in [0, 1], got 1.5");
  EXPECT_EQ(read_gains(with("force_limit = [0.0,", "force_limit = [inf,"), back), "");
  EXPECT_EQ(back.force_limit[0], cfg::kInf);
  EXPECT_EQ(read_gains(with("tde_delay_s = 0.2", "tde_delay_ms = 200.0"), back),
            "gains.tde_delay_ms is no longer read: renamed to tde_delay_s, in seconds (200 ms = "
            "0.2)");
}

// override_document() (auv-sim can --set node.* / fw.*): the shipped files printed back after
// an assignment parse to exactly the table the assignment gives (every other value, float bits
// included, unchanged), a missing table is created for the schema reader to refuse, and a value
// under a key that is not a table is refused.
TEST(ConfigOverride, ShippedFilesRoundTripWithOnlyTheAssignedKeyChanged) {
  int files = 0;
  for (const std::string path : {AUV_TEST_FW_TOML, AUV_TEST_NODE_TOML, AUV_TEST_SCENARIO_TOML}) {
    std::string text;
    std::string err;
    ASSERT_TRUE(auv::hal::read_text_file(path, text, err)) << err;
    toml::table expect;
    ASSERT_TRUE(cfg::parse_document(text, expect, err)) << err;
    std::string key;
    ASSERT_EQ(cfg::apply_assignment(expect, "extra.value_s=0.1", key), "");
    EXPECT_EQ(key, "extra.value_s");
    std::string out;
    ASSERT_TRUE(cfg::override_document(text, {"extra.value_s=0.1"}, out, err)) << err;
    toml::table got;
    ASSERT_TRUE(cfg::parse_document(out, got, err)) << path << ": " << err;
    EXPECT_TRUE(got == expect) << path;
    ++files;
  }
  EXPECT_EQ(files, 3);
  std::string out;
  std::string err;
  EXPECT_TRUE(cfg::override_document("[a]\nb = 1.0\n", {"a.b=2", "c.d=word"}, out, err));
  toml::table t;
  ASSERT_TRUE(cfg::parse_document(out, t, err)) << err;
  EXPECT_EQ(t["a"]["b"].value<std::int64_t>(), 2);
  EXPECT_EQ(t["c"]["d"].value<std::string>(), "word");
  EXPECT_FALSE(cfg::override_document("[a]\nb = 1.0\n", {"a.b.c=2"}, out, err));
  EXPECT_NE(err.find("'a.b' is not a table"), std::string::npos) << err;
  EXPECT_FALSE(cfg::override_document("[a]\nb = 1.0\n", {"a.b"}, out, err));
  EXPECT_NE(err.find("expected key=value"), std::string::npos) << err;
}

// One parser, two wordings of its failure: the config files' "TOML syntax error at line L,
// column C: ..." (the caller prefixes "config:") and a named source's "file:L:C: TOML syntax
// error: ..." (scenario and sweep files), with the same place and description; invalid UTF-8 is
// refused before toml++ sees it, with its byte offset.
TEST(ParseDocument, BothWordingsNameTheSamePlace) {
  toml::table t;
  std::string plain;
  std::string named;
  const std::string text = "a = 1\nb = = 2\n";
  EXPECT_FALSE(cfg::parse_document(text, t, plain));
  EXPECT_FALSE(cfg::parse_named_document(text, "spec.toml", t, named));
  const std::string head = "TOML syntax error at line 2, column ";
  ASSERT_EQ(plain.rfind(head, 0), 0U) << plain;
  const std::size_t colon = plain.find(": ", head.size());
  ASSERT_NE(colon, std::string::npos) << plain;
  const std::string column = plain.substr(head.size(), colon - head.size());
  const std::string description = plain.substr(colon + 2);
  EXPECT_FALSE(description.empty());
  EXPECT_EQ(named, "spec.toml:2:" + column + ": TOML syntax error: " + description);

  const std::string bad_utf8 = "a = \"\xFF\"\n";
  EXPECT_FALSE(cfg::parse_document(bad_utf8, t, plain));
  EXPECT_EQ(plain, "invalid UTF-8 at byte offset 5");
  EXPECT_FALSE(cfg::parse_named_document(bad_utf8, "spec.toml", t, named));
  EXPECT_EQ(named, "spec.toml: invalid UTF-8 at byte offset 5");

  ASSERT_TRUE(cfg::parse_named_document("a = 1\n", "spec.toml", t, named)) << named;
  EXPECT_EQ(t["a"].value<std::int64_t>(), 1);
}

}  // namespace
