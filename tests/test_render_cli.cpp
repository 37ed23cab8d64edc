#ifndef AEROBATCH_CLI_PATH
#error
#endif
#include <gtest/gtest.h>
TEST(Stub, Stub) {}
