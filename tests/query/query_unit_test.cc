// Pure parts of the query API: page tokens, page sizes, day validation, array parsing, content
// types.
#include <gtest/gtest.h>

#include "gateway/query_api.h"
#include "gateway/static_files.h"
#include "storage/db/query.h"

namespace ambulo::gateway {
namespace {

namespace db = storage::db;

TEST(PageToken, RoundTripsFieldsWithAnyBytes) {
  const std::vector<std::string> fields = {"S1", "", "a/b+c=d", "P\xc3\xa9"};
  const std::string token = EncodePageToken("ListPatients", fields);
  for (char c : token) EXPECT_TRUE(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_');
  auto back = DecodePageToken(token, "ListPatients", fields.size());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(*back, fields);
}

TEST(PageToken, RejectsOtherMethodsAndGarbage) {
  const std::string token = EncodePageToken("GetTimeline", {"1", "2"});
  EXPECT_EQ(DecodePageToken(token, "ListAlerts", 2).status().code(),
            motion::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodePageToken(token, "GetTimeline", 3).status().code(),
            motion::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodePageToken("!!not base64!!", "GetTimeline", 2).status().code(),
            motion::StatusCode::kInvalidArgument);
  EXPECT_NE(DecodePageToken("!!", "GetTimeline", 2).status().message().find("page_token"),
            std::string::npos);
}

TEST(PageSize, DefaultsAndClamps) {
  EXPECT_EQ(EffectivePageSize(0, kTimelinePage), kTimelinePage.default_size);
  EXPECT_EQ(EffectivePageSize(7, kTimelinePage), 7);
  EXPECT_EQ(EffectivePageSize(1u << 30, kTimelinePage), kTimelinePage.max_size);
}

TEST(ValidateDay, AcceptsCalendarDatesOnly) {
  EXPECT_TRUE(db::ValidateDay("2024-02-29", "from_day").ok());
  EXPECT_FALSE(db::ValidateDay("2023-02-29", "from_day").ok());
  EXPECT_FALSE(db::ValidateDay("2023-13-01", "from_day").ok());
  EXPECT_FALSE(db::ValidateDay("2023-1-01", "from_day").ok());
  EXPECT_FALSE(db::ValidateDay("", "to_day").ok());
  EXPECT_NE(db::ValidateDay("x", "to_day").message().find("to_day"), std::string::npos);
}

TEST(ParseTextArray, HandlesQuotesEscapesAndNull) {
  auto a = db::ParseTextArray(R"({a,"b c","d\"e",NULL,"NULL",""})");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(*a, (std::vector<std::string>{"a", "b c", "d\"e", "", "NULL", ""}));
  auto empty = db::ParseTextArray("{}");
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->empty());
  EXPECT_FALSE(db::ParseTextArray("a,b").ok());
  EXPECT_FALSE(db::ParseTextArray(R"({"unterminated})").ok());
}

TEST(ContentType, ByExtension) {
  EXPECT_EQ(ContentTypeFor("index.html"), "text/html; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("a/b/app.JS"), "text/javascript; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("s.css"), "text/css; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("x.svg"), "image/svg+xml");
  EXPECT_EQ(ContentTypeFor("blob"), "application/octet-stream");
}

}  // namespace
}  // namespace ambulo::gateway
