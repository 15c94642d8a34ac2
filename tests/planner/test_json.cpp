// The C++ tools' JSON writer (tools/json/include/wmr/json.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "wmr/json.hpp"

TEST(Json, MembersInOrderOnePerLine)
{
    wmr::json::Object j(10);
    j.num("eta", 0.5).count("n", 17001u).integer("k", -3).boolean("ok", true).str("mode", "online");
    j.nums("goal", {1.5, 7.0, 90.0}).null("none");
    EXPECT_EQ(j.text(), "{\n  \"eta\": 0.5,\n  \"n\": 17001,\n  \"k\": -3,\n  \"ok\": true,\n"
                        "  \"mode\": \"online\",\n  \"goal\": [1.5, 7, 90],\n  \"none\": null\n}\n");
    EXPECT_EQ(wmr::json::Object(17).text(), "{\n}\n");
}

TEST(Json, NumbersWithTheirDigitsAndNullWhenNotFinite)
{
    EXPECT_EQ(wmr::json::number(0.1, 17), "0.10000000000000001");
    EXPECT_EQ(wmr::json::number(0.1, 10), "0.1");
    EXPECT_EQ(wmr::json::number(NAN, 17), "null");
    EXPECT_EQ(wmr::json::number(-INFINITY, 10), "null");
}

TEST(Json, StringsEscapedAsRfc8259Asks)
{
    EXPECT_EQ(wmr::json::string("a\"b\\c"), "\"a\\\"b\\\\c\"");
    EXPECT_EQ(wmr::json::string(std::string("t\tn\n") + '\x01'), "\"t\\u0009n\\u000a\\u0001\"");
}
