#include "client/live_link_csv.h"

#include <filesystem>
#include <fstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace facetune::client {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::string WriteCsv(const std::string& name, const std::string& text) {
  const std::string path =
      (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(path) << text;
  return path;
}

constexpr char kHeader[] =
    "Timecode,BlendShapeCount,EyeBlinkLeft,JawOpen,TongueOut,HeadYaw,"
    "LeftEyePitch\n";

TEST(LiveLinkCsvTest, ReadsTheBlendshapeColumnsOfEachRow) {
  const std::string path =
      WriteCsv("take_ok.csv", std::string(kHeader) +
                                  "10:00:00:00.000,3,0.5,0.25,0,0.1,0.2\n\n"
                                  "10:00:00:01.000,3,1,0,0.75,0.1,0.2\n");
  auto take = ReadLiveLinkCsv(path);
  ASSERT_TRUE(take.ok()) << take.status();
  EXPECT_THAT(take->names, ElementsAre("eyeBlinkLeft", "jawOpen", "tongueOut"));
  EXPECT_THAT(take->timecodes,
              ElementsAre("10:00:00:00.000", "10:00:00:01.000"));
  ASSERT_EQ(take->weights.size(), 2u);
  EXPECT_THAT(take->weights[1], ElementsAre(1.0f, 0.0f, 0.75f));
}

TEST(LiveLinkCsvTest, BadFilesNameTheLine) {
  const auto message = [](const std::string& name, const std::string& text) {
    return std::string(
        ReadLiveLinkCsv(WriteCsv(name, text)).status().message());
  };
  EXPECT_THAT(message("no_timecode.csv", "Frame,JawOpen\n1,0\n"),
              HasSubstr(":1: the first column must be Timecode"));
  EXPECT_THAT(message("unknown.csv", "Timecode,BlendShapeCount,JawWide\n"),
              HasSubstr("'JawWide' is not an ARKit blendshape name"));
  EXPECT_THAT(
      message("short.csv", std::string(kHeader) + "10:00:00:00.000,3\n"),
      HasSubstr("short.csv:2: 2 columns; the header has 7"));
  EXPECT_THAT(message("nan.csv", std::string(kHeader) + "t,3,0.5,x,0,0,0\n"),
              HasSubstr("nan.csv:2: column 4 (JawOpen): 'x' is not a number"));
  EXPECT_THAT(message("empty.csv", kHeader), HasSubstr("no frames"));
  EXPECT_EQ(ReadLiveLinkCsv("/nonexistent/take.csv").status().code(),
            absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace facetune::client
