// Placeholder: replaced by the stability suite.
#include <gtest/gtest.h>
TEST(Stability, Placeholder) { GTEST_SKIP() << "placeholder"; }
