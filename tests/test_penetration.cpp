// Placeholder: replaced by the penetration kernel tests.
#include <gtest/gtest.h>
TEST(Penetration, Placeholder) { GTEST_SKIP() << "placeholder"; }
