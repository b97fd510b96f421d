// Frame specs: one row per example of framespec.h, oiiotool's own table, and the error cases.
#include "core/framespec/framespec.h"

#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

namespace celwater {
namespace {

class FrameSpecTest : public ::testing::Test {
protected:
    struct Row {
        std::string spec;
        std::vector<int> expected;
    };
};

TEST_F(FrameSpecTest, ExamplesExpand) {
    const std::vector<Row> rows = {
        // The examples of framespec.h, in order.
        {"1001", {1001}},
        {"1001-1005", {1001, 1002, 1003, 1004, 1005}},
        {"1-10x2", {1, 3, 5, 7, 9}},
        {"1-10x3", {1, 4, 7, 10}},
        {"10-1", {10, 9, 8, 7, 6, 5, 4, 3, 2, 1}},
        {"10-1x3", {10, 7, 4, 1}},
        {"1-10x-3", {10, 7, 4, 1}},
        {"1-10y-3", {9, 8, 6, 5, 3, 2}},
        {"1-10y3", {2, 3, 5, 6, 8, 9}},
        {"1-5y2", {2, 4}},
        {"1-3,7,10-20x5", {1, 2, 3, 7, 10, 15, 20}},
        {"-5-5x5", {-5, 0, 5}},
        {"-10--8", {-10, -9, -8}},
        {"3--1", {3, 2, 1, 0, -1}},
        {"-3", {-3}},
        {"5,1-3,2", {5, 1, 2, 3, 2}},
        // oiiotool's table (src/libutil/filesystem_test.cpp).
        {"3", {3}},
        {"1-5", {1, 2, 3, 4, 5}},
        {"5-1", {5, 4, 3, 2, 1}},
        {"1-3,6,10-12", {1, 2, 3, 6, 10, 11, 12}},
        {"1-5x2", {1, 3, 5}},
        // More corners.
        {"-5-5", {-5, -4, -3, -2, -1, 0, 1, 2, 3, 4, 5}},
        {"7-7", {7}},
        {"7-7y2", {}},
        {"1-2x5", {1}},
        {"10-1x-3", {10, 7, 4, 1}},
        {"0", {0}},
        {"2147483646-2147483647", {2147483646, 2147483647}},
        {"-2147483648", {std::numeric_limits<int>::min()}},
    };
    for (const Row& row : rows) {
        SCOPED_TRACE(row.spec);
        EXPECT_EQ(parseFrameSpec(row.spec), row.expected);
    }
}

TEST_F(FrameSpecTest, ErrorsNameThePieceAndTheForm) {
    const std::vector<std::string> bad = {
        "",        "1-x",       "x",     "1-",     "-",      "1--",   "1,,2", "1,",
        ",1",      " 1",        "1 ",    "1 -5",   "1-5 x2", "1-5x",  "1-5x0", "1-5y0",
        "1-5x2x3", "1x2",       "1-5z2", "+5",     "1.5",    "1-5x+2", "--5", "1-2-3",
        "99999999999", "2147483648", "-2147483649", "1-2000000000",
    };
    for (const std::string& spec : bad) {
        SCOPED_TRACE(spec);
        EXPECT_THROW(parseFrameSpec(spec), FrameSpecError);
    }
    try {
        parseFrameSpec("1-3,1-x,7");
        FAIL() << "no throw";
    } catch (const FrameSpecError& e) {
        EXPECT_STREQ(e.what(), "bad frame range \"1-x\": expected N, N-M, N-MxS or N-MyS");
    }
    try {
        parseFrameSpec("1-10x0");
        FAIL() << "no throw";
    } catch (const std::invalid_argument& e) {  // FrameSpecError is an invalid_argument
        EXPECT_NE(std::string(e.what()).find("\"1-10x0\""), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("step"), std::string::npos);
    }
}

TEST_F(FrameSpecTest, UniqueSorted) {
    EXPECT_EQ(uniqueSorted(parseFrameSpec("5,1-3,2,10-8")),
              (std::vector<int>{1, 2, 3, 5, 8, 9, 10}));
    EXPECT_EQ(uniqueSorted({}), std::vector<int>{});
}

TEST_F(FrameSpecTest, FormatCompactsAndRoundTrips) {
    std::vector<int> frames;
    for (int f = 1001; f <= 1010; ++f) frames.push_back(f);
    frames.push_back(1020);
    const std::vector<Row> rows = {
        {"1001-1010,1020", frames},
        {"1-7x2", {1, 3, 5, 7}},
        {"5-3", {5, 4, 3}},
        {"1,5", {1, 5}},
        {"1-2", {1, 2}},
        {"1,1-2", {1, 1, 2}},
        {"2-3,5-6,8-9", {2, 3, 5, 6, 8, 9}},
        {"10-1x3", {10, 7, 4, 1}},
        {"-3-3x3", {-3, 0, 3}},
        {"7", {7}},
        {"", {}},
    };
    for (const Row& row : rows) {
        SCOPED_TRACE(row.spec);
        EXPECT_EQ(formatFrameList(row.expected), row.spec);
        if (!row.spec.empty()) EXPECT_EQ(parseFrameSpec(row.spec), row.expected);
    }
    // Any list survives the round trip.
    const std::vector<int> odd = {3,   3, 3, 9, -4, -5, -6, 100, 0, std::numeric_limits<int>::max(),
                                  std::numeric_limits<int>::min(), 0};
    EXPECT_EQ(parseFrameSpec(formatFrameList(odd)), odd);
}

TEST_F(FrameSpecTest, FramesOfRange) {
    EXPECT_EQ(framesOfRange(1001, 1010, 4), (std::vector<int>{1001, 1005, 1009}));
    EXPECT_EQ(framesOfRange(1, 3, 1), (std::vector<int>{1, 2, 3}));
    EXPECT_EQ(framesOfRange(5, 5, 2), (std::vector<int>{5}));
    EXPECT_EQ(framesOfRange(-2, 2, 2), (std::vector<int>{-2, 0, 2}));
    EXPECT_THROW(framesOfRange(1, 10, 0), FrameSpecError);
    EXPECT_THROW(framesOfRange(1, 10, -1), FrameSpecError);
    EXPECT_THROW(framesOfRange(10, 1, 1), FrameSpecError);
}

}  // namespace
}  // namespace celwater
