// SPDX-License-Identifier: Apache-2.0
#include <openvdb/openvdb.h>

#include <gtest/gtest.h>

int main(int argc, char** argv)
{
    openvdb::initialize();  // register grid types before any test reads a file
    ::testing::InitGoogleTest(&argc, argv);
    return RUN_ALL_TESTS();
}
