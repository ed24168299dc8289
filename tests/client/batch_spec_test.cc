// Jobs files (client/batch_spec.h): CSV quoting, columns in any order and
// case, lists, relative and absolute paths; JSONL; the errors naming the
// file and line.
#include "client/batch_spec.h"

#include <fstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/client_test_fixture.h"

namespace facetune::client {
namespace {

using ::facetune::client::testing::ClientTest;
using ::testing::HasSubstr;

TEST_F(ClientTest, JobsFilesParse) {
  std::ofstream(Path("j.csv"))
      << "Input, output ,expression,alpha,expressions,neutral_face,style_mesh\n"
      << "\"a, b.obj\",/abs/out.obj,smile,0.25,\"smile,jaw_open\",n.obj,\n"
      << "c.obj,d.obj,,,smile;jaw_open,,\"s \"\"q\"\".obj\"\n";
  auto jobs = ReadJobsFile(Path("j.csv"));
  ASSERT_TRUE(jobs.ok()) << jobs.status();
  ASSERT_EQ(jobs->size(), 2u);
  const BatchJob& a = (*jobs)[0];
  EXPECT_EQ(a.origin, Path("j.csv") + ":2");
  EXPECT_EQ(a.input, Path("a, b.obj"));
  EXPECT_EQ(a.output, "/abs/out.obj");
  EXPECT_EQ(a.expression, "smile");
  ASSERT_TRUE(a.alpha.has_value());
  EXPECT_FLOAT_EQ(*a.alpha, 0.25f);
  EXPECT_THAT(a.expressions, ::testing::ElementsAre("smile", "jaw_open"));
  EXPECT_EQ(a.neutral_face, Path("n.obj"));
  const BatchJob& c = (*jobs)[1];
  EXPECT_FALSE(c.alpha.has_value());
  EXPECT_THAT(c.expressions, ::testing::ElementsAre("smile", "jaw_open"));
  EXPECT_EQ(c.style_mesh, Path("s \"q\".obj"));

  std::ofstream(Path("j.jsonl"))
      << R"({"input": "a.obj", "output": "b.obj", "alpha": 2, "expressions": ["smile"]})"
      << "\n\n# skipped\n"
      << R"({"input": "c.obj", "output": "d.obj", "colour": "red"})"
      << "\n";
  auto bad = ReadJobsFile(Path("j.jsonl"));
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status().message(), HasSubstr("j.jsonl:4"));
  EXPECT_THAT(bad.status().message(), HasSubstr("unknown key 'colour'"));

  std::ofstream(Path("k.csv")) << "input,output,colour\n";
  EXPECT_THAT(ReadJobsFile(Path("k.csv")).status().message(),
              HasSubstr("unknown column 'colour'"));
  std::ofstream(Path("m.csv")) << "input,output\na.obj\n";
  EXPECT_THAT(ReadJobsFile(Path("m.csv")).status().message(),
              HasSubstr("m.csv:2: needs an input and an output"));
  std::ofstream(Path("n.csv")) << "input,output,alpha\na.obj,b.obj,lots\n";
  EXPECT_THAT(ReadJobsFile(Path("n.csv")).status().message(),
              HasSubstr("alpha 'lots' is not a number"));
  EXPECT_EQ(ReadJobsFile(Path("jobs.txt")).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace facetune::client
