#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "util/error.h"
#include "util/fields.h"

using namespace tddm;

namespace {

struct Inner {
  double rate = 0.5;
};

struct Settings {
  int steps = 2;
  std::string mode = "fast";
  Inner inner;
  std::vector<double> pair = {1.0, 2.0};
};

const Fields<Settings>& fields() {
  static const Fields<Settings> f = Fields<Settings>()
                                        .add("steps", &Settings::steps, at_least(1))
                                        .add("mode", &Settings::mode, one_of({"fast", "exact"}))
                                        .add_at<double>("inner.rate", [](auto& s) -> auto& { return s.inner.rate; }, within(0.0, 1.0))
                                        .add("pair", &Settings::pair);
  return f;
}

std::string error_of(const json& j) {
  try {
    fields().read(j, "run.json", "sampler.");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Fields, DefaultsComeFromTheInitializersNestedByDots) {
  EXPECT_EQ(fields().defaults(), json::parse(R"({"steps": 2, "mode": "fast", "inner": {"rate": 0.5}, "pair": [1.0, 2.0]})"));
}

TEST(Fields, ReadsOverTheDefaultsAndWritesBack) {
  const Settings s = fields().read(json::parse(R"({"inner": {"rate": 0.25}, "mode": "exact"})"), "run.json");
  EXPECT_EQ(s.steps, 2);
  EXPECT_EQ(s.mode, "exact");
  EXPECT_DOUBLE_EQ(s.inner.rate, 0.25);
  EXPECT_EQ(fields().read(fields().write(s), "again").inner.rate, 0.25);
}

TEST(Fields, ErrorsNameTheKeyWithItsPrefix) {
  EXPECT_EQ(error_of({{"steps", 0}}), "run.json: key 'sampler.steps' must be >= 1, got 0");
  EXPECT_EQ(error_of({{"inner", {{"rate", 1.5}}}}), "run.json: key 'sampler.inner.rate' must lie in [0, 1], got 1.5");
  EXPECT_EQ(error_of({{"mode", "slow"}}), "run.json: key 'sampler.mode' must be one of \"fast\", \"exact\", got \"slow\"");
  EXPECT_NE(error_of({{"stpes", 3}}).find("stpes"), std::string::npos);  // unknown keys: resolve_config names them
  EXPECT_NE(error_of({{"steps", "3"}}).find("steps"), std::string::npos);  // wrong type
  EXPECT_EQ(error_of({{"steps", 3}}), "");
  // Ranges reject NaN and infinities, and a half-open range its upper end.
  EXPECT_EQ(at_least(0.0)(std::numeric_limits<double>::infinity()), "must be >= 0");
  EXPECT_EQ(within(0.0, 1.0)(std::nan("")), "must lie in [0, 1]");
  EXPECT_EQ(from_below(0.0, 1.0)(1.0), "must lie in [0, 1)");
  EXPECT_EQ(from_below(0.0, 1.0)(0.999), "");
}
