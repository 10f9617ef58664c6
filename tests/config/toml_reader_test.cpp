// Strict TOML reading: every accessor, defaults recorded in resolved(), unknown keys refused by finish()
// with their full dotted path, wrong types and range checks with "key = value: reason" messages, and
// parse_file errors that name the file (and the line of a syntax error).
#include "core/config/toml_reader.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace amb::config {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

// The message of the ConfigError `f` throws ("" if none).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

const toml::table kDoc = toml::parse(R"(
  rate = 2.5
  count = 7
  whole = 3
  name = "beam"
  on = true
  values = [1, 2.5, -3]
  names = ["a", "b"]
  [link]
  velocity_factor = 1.4
  [link.uplink]
  delay_s = 1e-3
  [link.uplink.loss]
  model = "bernoulli"
  probability = 0.2
  [[stage]]
  gain = 1.0
  [[stage]]
  gain = 2.0
)");

TEST(TableReader, ReadsEveryKindOfValue) {
  TableReader r(&kDoc, "");
  EXPECT_EQ(r.number("rate", std::nullopt), 2.5);
  EXPECT_EQ(r.number("whole", std::nullopt), 3.0);  // an integer is accepted as a number
  EXPECT_EQ(r.integer("count", std::nullopt), 7);
  EXPECT_EQ(r.string("name", std::nullopt, {"beam", "rotor"}), "beam");
  EXPECT_TRUE(r.boolean("on", std::nullopt));
  EXPECT_EQ(r.number_array("values", std::nullopt), (std::vector<double>{1.0, 2.5, -3.0}));
  EXPECT_EQ(r.string_array("names", std::nullopt), (std::vector<std::string>{"a", "b"}));
  const toml::table* link = r.table("link");
  ASSERT_NE(link, nullptr);
  EXPECT_EQ(r.table("absent"), nullptr);
  const auto stages = r.table_array("stage");
  ASSERT_EQ(stages.size(), 2u);
  EXPECT_EQ(stages[1]->get("gain")->value<double>(), 2.0);
  EXPECT_TRUE(r.table_array("no_stages").empty());
  EXPECT_TRUE(r.has("rate"));
  EXPECT_FALSE(r.has("absent"));
  EXPECT_NO_THROW(r.finish());
}

TEST(TableReader, DefaultsAreUsedAndRecordedInResolved) {
  const toml::table empty;
  TableReader r(&empty, "plant");
  EXPECT_EQ(r.number("gain", 1.5), 1.5);
  EXPECT_EQ(r.integer("seed", 42), 42);
  EXPECT_EQ(r.string("kind", "constant"), "constant");
  EXPECT_FALSE(r.boolean("verbose", false));
  EXPECT_EQ(r.number_array("t", std::vector<double>{0.0, 1.0}).size(), 2u);
  r.finish();
  const toml::table& res = r.resolved();
  EXPECT_EQ(res["gain"].value<double>(), 1.5);
  EXPECT_EQ(res["seed"].value<std::int64_t>(), 42);
  EXPECT_EQ(res["kind"].value<std::string>(), "constant");
  EXPECT_EQ(res["verbose"].value<bool>(), false);
  ASSERT_TRUE(res["t"].is_array());
  EXPECT_EQ(res["t"].as_array()->size(), 2u);
  // A reader on no table at all behaves as an empty one.
  TableReader none(nullptr, "missing");
  EXPECT_EQ(none.number("x", 3.0), 3.0);
  EXPECT_EQ(none.table("sub"), nullptr);
  EXPECT_NO_THROW(none.finish());
  EXPECT_THAT(error_of([&] { none.number("y", std::nullopt); }),
              HasSubstr("missing.y: required key is missing"));
}

TEST(TableReader, ResolvedMergesSubTables) {
  TableReader root(&kDoc, "");
  TableReader link(root.table("link"), root.key_path("link"));
  link.number("velocity_factor", std::nullopt);
  link.number("equipment_latency_s", 0.0);
  root.put_table("link", link.resolved());
  EXPECT_EQ(root.resolved()["link"]["equipment_latency_s"].value<double>(), 0.0);
  EXPECT_EQ(root.resolved()["link"]["velocity_factor"].value<double>(), 1.4);
}

TEST(TableReader, UnknownKeysAreRejectedWithTheFullDottedPath) {
  TableReader root(&kDoc, "");
  TableReader link(root.table("link"), root.key_path("link"));
  TableReader up(link.table("uplink"), link.key_path("uplink"));
  EXPECT_EQ(up.path(), "link.uplink");
  TableReader loss(up.table("loss"), up.key_path("loss"));
  loss.string("model", std::nullopt);
  // "probability" was never read.
  EXPECT_EQ(error_of([&] { loss.finish(); }), "link.uplink.loss.probability: unknown key");
  loss.number("probability", std::nullopt);
  EXPECT_NO_THROW(loss.finish());
  // The root has many unread keys; one of them is named, with no leading dot.
  const std::string msg = error_of([&] { root.finish(); });
  EXPECT_THAT(msg, HasSubstr(": unknown key"));
  EXPECT_THAT(msg, ::testing::Not(StartsWith(".")));
  // "velocity_factor" unread at link level:
  EXPECT_EQ(error_of([&] { link.finish(); }), "link.velocity_factor: unknown key");
}

TEST(TableReader, WrongTypesNameKeyValueAndExpectedType) {
  TableReader r(&kDoc, "doc");
  EXPECT_EQ(error_of([&] { r.number("name", std::nullopt); }), "doc.name = \"beam\": must be a number");
  EXPECT_EQ(error_of([&] { r.integer("rate", std::nullopt); }), "doc.rate = 2.5: must be an integer");
  EXPECT_EQ(error_of([&] { r.boolean("count", std::nullopt); }), "doc.count = 7: must be true or false");
  EXPECT_EQ(error_of([&] { r.string("on", std::nullopt); }), "doc.on = true: must be a string");
  EXPECT_EQ(error_of([&] { r.number_array("rate", std::nullopt); }),
            "doc.rate = 2.5: must be an array of numbers");
  EXPECT_EQ(error_of([&] { r.number_array("names", std::nullopt); }),
            "doc.names[0] = \"a\": must be a number");
  EXPECT_EQ(error_of([&] { r.string_array("values", std::nullopt); }), "doc.values[0] = 1: must be a string");
  EXPECT_EQ(error_of([&] { r.table("rate"); }), "doc.rate = 2.5: must be a table");
  EXPECT_EQ(error_of([&] { r.table_array("link"); }), "doc.link = a table: must be an array of tables");
  EXPECT_EQ(error_of([&] { r.number("link", std::nullopt); }), "doc.link = a table: must be a number");
  EXPECT_EQ(error_of([&] {
              r.string("name", std::nullopt, {"rotor", "sine"});
            }),
            "doc.name = \"beam\": must be one of rotor, sine");
  EXPECT_EQ(error_of([&] { r.number("absent", std::nullopt); }), "doc.absent: required key is missing");
}

TEST(TableReader, RangeChecksUseTheDocumentedMessageFormat) {
  TableReader root(&kDoc, "");
  TableReader link(root.table("link"), "link");
  EXPECT_EQ(error_of([&] { link.number("velocity_factor", std::nullopt, in_range(0.0, 1.0, true, false)); }),
            "link.velocity_factor = 1.4: must be in (0, 1]");
  EXPECT_EQ(error_of([&] { link.number("velocity_factor", std::nullopt, in_range(2.0, 3.0)); }),
            "link.velocity_factor = 1.4: must be in [2, 3]");
  EXPECT_EQ(error_of([&] { link.number("velocity_factor", std::nullopt, in_range(0.0, 1.4, false, true)); }),
            "link.velocity_factor = 1.4: must be in [0, 1.4)");
  EXPECT_NO_THROW(link.number("velocity_factor", std::nullopt, in_range(0.0, 1.4)));
  TableReader r(&kDoc, "doc");
  EXPECT_NO_THROW(r.number("rate", std::nullopt, positive()));
  EXPECT_EQ(error_of([&] { r.number("x", -1.0, positive()); }), "doc.x = -1: must be > 0");
  EXPECT_EQ(error_of([&] { r.number("x", 0.0, positive()); }), "doc.x = 0: must be > 0");
  EXPECT_NO_THROW(r.number("x", 0.0, non_negative()));
  EXPECT_EQ(error_of([&] { r.number("x", -0.5, non_negative()); }), "doc.x = -0.5: must be >= 0");
  EXPECT_EQ(error_of([&] { r.integer("count", std::nullopt, in_range(0, 5)); }),
            "doc.count = 7: must be in [0, 5]");
  EXPECT_EQ(error_of([&] { r.integer("n", -3, non_negative()); }), "doc.n = -3: must be >= 0");
  // Checks pass through the NumberCheck functions directly as well.
  EXPECT_EQ(positive()(1.0), "");
  EXPECT_EQ(in_range(0.0, 1.0, true, true)(1.0), "must be in (0, 1)");
}

TEST(TableReader, ARangeSaysWhereItComesFromAndArraysAndOtherValuesAreCheckedAlike) {
  const toml::table t = toml::parse("to_rpm = 2e4\ncpus = [1, 2000]");
  TableReader r(&t, "plant.speed");
  EXPECT_EQ(error_of([&] {
              r.number("to_rpm", std::nullopt, in_range(0.0, 18000.0, false, false, "max_speed_rpm"));
            }),
            "plant.speed.to_rpm = 20000: must be in [0, 18000] (max_speed_rpm)");
  EXPECT_EQ(error_of([&] { r.number_array("cpus", std::nullopt, in_range(0, 1023)); }),
            "plant.speed.cpus[1] = 2000: must be in [0, 1023]");
  EXPECT_EQ(r.number_array("cpus", std::nullopt, in_range(0, 2000)), (std::vector<double>{1, 2000}));
  // The same check for a value that does not come from a table (a CSV row, a hand-built config).
  EXPECT_EQ(error_of([] { check_number("file.csv.speed_rpm[3]", 1e308, in_range(0.0, 1.0)); }),
            "file.csv.speed_rpm[3] = 1e+308: must be in [0, 1]");
  EXPECT_EQ(error_of([] { check_number("k", std::nan("")); }), "k = nan: must be finite");
  EXPECT_NO_THROW(check_number("k", 0.5, in_range(0.0, 1.0)));
}

TEST(TableReader, NonFiniteNumbersAreRejected) {
  const toml::table t = toml::parse("a = inf\nb = nan\nc = [1.0, -inf]");
  TableReader r(&t, "x");
  EXPECT_EQ(error_of([&] { r.number("a", std::nullopt); }), "x.a = inf: must be finite");
  EXPECT_EQ(error_of([&] { r.number("b", std::nullopt); }), "x.b = nan: must be finite");
  EXPECT_EQ(error_of([&] { r.number_array("c", std::nullopt); }), "x.c[1] = -inf: must be finite");
}

TEST(TableReader, FailFormatsKeyValueAndReason) {
  TableReader r(&kDoc, "magnets");
  EXPECT_EQ(error_of([&] { r.fail("gap_angle_rad", "0.01", "must exceed beam.rail_angle_rad"); }),
            "magnets.gap_angle_rad = 0.01: must exceed beam.rail_angle_rad");
  EXPECT_EQ(format_number(1.4), "1.4");
  EXPECT_EQ(format_number(0.1 + 0.2), "0.30000000000000004");  // shortest round trip, not rounded
  EXPECT_EQ(format_number(-2.0), "-2");
}

class ParseFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("amb_toml_reader_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  std::filesystem::path dir_;
};

TEST_F(ParseFile, ReadsAGoodFile) {
  const std::string f = write("good.toml", "[beam]\ninertia_kg_m2 = 0.05\n");
  const toml::table t = parse_file(f);
  EXPECT_EQ(t["beam"]["inertia_kg_m2"].value<double>(), 0.05);
}

TEST_F(ParseFile, MissingFileIsAConfigErrorNamingTheFile) {
  const std::string f = (dir_ / "nope.toml").string();
  const std::string msg = error_of([&] { parse_file(f); });
  EXPECT_THAT(msg, HasSubstr(f));
  EXPECT_THAT(msg, HasSubstr("cannot open"));
}

TEST_F(ParseFile, SyntaxErrorNamesTheFileAndLine) {
  const std::string f = write("bad.toml", "[beam]\ninertia_kg_m2 = 0.05\ndamping = = 3\n");
  const std::string msg = error_of([&] { parse_file(f); });
  EXPECT_THAT(msg, StartsWith(f + ":3:"));
  // A duplicate key is a syntax error too.
  const std::string g = write("dup.toml", "a = 1\nb = 2\n\na = 3\n");
  EXPECT_THAT(error_of([&] { parse_file(g); }), StartsWith(g + ":4:"));
}

}  // namespace
}  // namespace amb::config
