#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "util/config.h"
#include "util/error.h"
#include "util/files.h"

using tddm::json;

namespace {
std::string write_tmp(const std::string& name, const std::string& text) {
  auto dir = std::filesystem::temp_directory_path() / "tddm_test_config";
  std::filesystem::create_directories(dir);
  auto path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}
}  // namespace

TEST(Config, IncludeMergesUnderneath) {
  write_tmp("base.json", R"({"a": 1, "b": {"c": 2, "d": 3}})");
  auto top = write_tmp("top.json", R"({"include": "base.json", "b": {"d": 4}})");
  json j = tddm::load_json_file(top);
  EXPECT_EQ(j["a"], 1);
  EXPECT_EQ(j["b"]["c"], 2);
  EXPECT_EQ(j["b"]["d"], 4);
  EXPECT_FALSE(j.contains("include"));
}

TEST(Config, OverridesParseJsonOrString) {
  json j = {{"a", {{"b", 1}}}};
  tddm::apply_override(j, "a.b=2.5");
  tddm::apply_override(j, "a.name=hello");
  tddm::apply_override(j, "a.list=[1,2]");
  EXPECT_DOUBLE_EQ(j["a"]["b"].get<double>(), 2.5);
  EXPECT_EQ(j["a"]["name"], "hello");
  EXPECT_EQ(j["a"]["list"].size(), 2u);
  EXPECT_THROW(tddm::apply_override(j, "novalue"), tddm::Error);
}

TEST(Config, UnknownKeyNamedWithSuggestion) {
  json schema = {{"decoder", {{"depth", 3}, {"layout", "channel"}}}};
  json user = {{"decoder", {{"detph", 2}}}};
  try {
    tddm::check_keys(user, schema, "model.json");
    FAIL() << "expected an error";
  } catch (const tddm::Error& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find("decoder.detph"), std::string::npos) << msg;
    EXPECT_NE(msg.find("decoder.depth"), std::string::npos) << msg;
  }
}

TEST(Config, WrongTypeNamed) {
  json schema = {{"steps", 10}, {"lr", 0.1}};
  EXPECT_NO_THROW(tddm::check_keys(json{{"lr", 1}}, schema, "x"));  // integer for a float is fine
  try {
    tddm::check_keys(json{{"steps", 1.5}}, schema, "train.json");
    FAIL();
  } catch (const tddm::Error& e) {
    EXPECT_NE(std::string(e.what()).find("'steps' must be an integer"), std::string::npos) << e.what();
  }
}

TEST(Config, MissingFileNamed) {
  try {
    tddm::load_json_file("/nonexistent/cfg.json");
    FAIL();
  } catch (const tddm::Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cfg.json"), std::string::npos);
  }
}

TEST(Config, RepeatedKeysAndDeepNestingAreRefusedNamingTheFile) {
  // The same key in two different objects is fine; twice in one object is an error (JSON keeps the last).
  const auto ok = write_tmp("twice_ok.json", R"({"a": {"x": 1}, "b": {"x": 2}})");
  EXPECT_EQ(tddm::load_json_file(ok)["b"]["x"], 2);
  const auto dup = write_tmp("twice.json", R"({"steps": 5, "optimizer": {"lr": 1e-3, "lr": 2e-3}})");
  try {
    tddm::load_json_file(dup);
    FAIL() << "a repeated key was accepted";
  } catch (const tddm::Error& e) {
    EXPECT_NE(std::string(e.what()).find(dup + ": key 'lr' appears twice in one object"), std::string::npos) << e.what();
  }
  const auto deep = write_tmp("deep.json", std::string(100000, '[') + std::string(100000, ']'));
  try {
    tddm::load_json_file(deep);
    FAIL() << "100 000 levels of nesting were accepted";
  } catch (const tddm::Error& e) {
    EXPECT_NE(std::string(e.what()).find("nested deeper than 64 levels"), std::string::npos) << e.what();
  }
}

TEST(Config, IncludesOfFilesThatAreNotRegularAreRefused) {
  // Found by fuzz_config: an include naming /dev/stdin (or a FIFO) blocked the reader for ever.
  for (const char* target : {"/dev/stdin", "/dev/zero", "/tmp"}) {
    const auto top = write_tmp("device.json", std::string(R"({"include": ")") + target + R"("})");
    try {
      tddm::load_json_file(top);
      FAIL() << "an include of " << target << " was read";
    } catch (const tddm::Error& e) {
      EXPECT_NE(std::string(e.what()).find(std::string(target) + ": not a regular file"), std::string::npos) << e.what();
    }
  }
}

TEST(Config, NumbersBeyondDoubleAreNamedErrors) {
  // Found by fuzz_config: nlohmann's out_of_range (406) escaped as an exception naming no file.
  const auto path = write_tmp("overflow.json", R"({"steps": 88.8988887E7777})");
  try {
    tddm::load_json_file(path);
    FAIL() << "a number beyond double was read";
  } catch (const tddm::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  nlohmann::json config = nlohmann::json::object();
  try {
    tddm::apply_override(config, "steps=1e999");
    FAIL() << "an override beyond double was applied";
  } catch (const tddm::Error& e) {
    EXPECT_NE(std::string(e.what()).find("steps=1e999"), std::string::npos) << e.what();
  }
}

TEST(Error, MessagesStayOneLineWhateverTheyQuote) {
  // Found by fuzz_checkpoint: a parameter name read from a corrupt file held a newline.
  const tddm::Error e(std::string("f.h5: parameter 'enc\nod\x01" "e' unknown"));
  EXPECT_STREQ(e.what(), "f.h5: parameter 'enc\\nod\\x01e' unknown");
}

TEST(Config, ABadJsonLineNamesTheFileAndLine) {
  EXPECT_EQ(tddm::parse_json_line(R"({"step": 3})", "m.jsonl", 1).value("step", 0), 3);
  try {
    tddm::parse_json_line(R"({"step": 3)", "m.jsonl", 7);
    FAIL() << "a torn line was read";
  } catch (const tddm::Error& e) {
    EXPECT_NE(std::string(e.what()).find("m.jsonl: line 7 is not JSON"), std::string::npos) << e.what();
  }
}

TEST(Files, SafeFileNameCannotLeaveItsFolder) {
  EXPECT_EQ(tddm::safe_file_name("val14-0003_left.turn"), "val14-0003_left.turn");
  EXPECT_EQ(tddm::safe_file_name("../../etc/passwd"), "_.._.._etc_passwd");
  EXPECT_EQ(tddm::safe_file_name(".."), "_..");
  EXPECT_EQ(tddm::safe_file_name(""), "_");
  EXPECT_EQ(tddm::safe_file_name("a b\nc"), "a_b_c");
  EXPECT_EQ(tddm::safe_file_name(std::string(300, 'x')).size(), 100u);
  for (const std::string id : {"../x", "/abs", "a/../../b", "..", "."})
    EXPECT_EQ(std::filesystem::path("out/" + tddm::safe_file_name(id)).lexically_normal().parent_path(), "out") << id;
}
