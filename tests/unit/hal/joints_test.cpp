#include "exc/hal/joints.hpp"

#include <gtest/gtest.h>

namespace exc::hal {
namespace {

TEST(Joints, NamesFollowIndexOrder) {
  EXPECT_EQ(name(Joint::Boom), "boom");
  EXPECT_EQ(name(Joint::Stick), "stick");
  EXPECT_EQ(name(Joint::Bucket), "bucket");
  EXPECT_EQ(index(Joint::Bucket), kJointCount - 1);
}

}  // namespace
}  // namespace exc::hal
