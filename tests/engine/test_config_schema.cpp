#include <gtest/gtest.h>

#include "config/config_schema.hpp"
#include "pipeline/engine/config.hpp"

namespace headtrack {
namespace {

struct Fixture {
  EngineConfig config;
  ConfigSchema schema;
  Fixture() { config.register_into(schema); }
};

TEST(ConfigSchema, LoadsKnownKeysAndKeepsDefaults) {
  Fixture f;
  ASSERT_TRUE(f.schema.load_string("pose:\n  iterations: 12\nmasks:\n  strip_px: [1, 2, 3, 4]\n", "t.yaml").ok());
  EXPECT_EQ(f.config.pose.iterations, 12);
  EXPECT_EQ(f.config.masks.strip_px, (std::vector<double>{1, 2, 3, 4}));
  EXPECT_DOUBLE_EQ(f.config.pose.absolute_threshold_px, 2.0);  // untouched default
}

TEST(ConfigSchema, UnknownKeyIsAnErrorNamingItAndTheLine) {
  Fixture f;
  const auto r = f.schema.load_string("pose:\n  iterations: 12\n  iteratoins: 3\n", "cfg.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("pose.iteratoins"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("cfg.yaml:3"), std::string::npos) << r.error().message;
}

TEST(ConfigSchema, OutOfRangeAndWrongTypeAreErrors) {
  Fixture f;
  auto r = f.schema.load_string("pose:\n  absolute_threshold_px: -1\n", "c.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("out of range"), std::string::npos);
  r = f.schema.load_string("pose:\n  iterations: ten\n", "c.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("pose.iterations"), std::string::npos);
  r = f.schema.load_string("masks:\n  volume: cube\n", "c.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("one of"), std::string::npos);
  r = f.schema.load_string("masks:\n  strip_px: [1, 2]\n", "c.yaml");
  ASSERT_FALSE(r.ok());
  r = f.schema.load_string("pose: [1, 2\n", "c.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("invalid YAML"), std::string::npos);
}

TEST(ConfigSchema, OverridesAndRoundTripThroughYaml) {
  Fixture f;
  ASSERT_TRUE(f.schema.apply_override("database.frame_cap=250").ok());
  EXPECT_EQ(f.config.database.frame_cap, 250);
  EXPECT_FALSE(f.schema.apply_override("database.nope=1").ok());
  EXPECT_FALSE(f.schema.apply_override("database.frame_cap").ok());
  const std::string yaml = f.schema.to_yaml();
  Fixture g;
  ASSERT_TRUE(g.schema.load_string(yaml, "dump.yaml").ok()) << yaml;
  EXPECT_EQ(g.config.database.frame_cap, 250);
}

}  // namespace
}  // namespace headtrack
