// The single-call subcommands' functions (client/commands.h: models,
// transfer, encode, decode, neutralize, interpolate, rig) against the real
// server library on loopback, compared with FaceModel called directly;
// their errors and messages.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/commands.h"
#include "client/rpc_client.h"
#include "core/mesh/mesh_io.h"
#include "facetune/v1/facetune.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/client/client_test_fixture.h"

namespace facetune::client {
namespace {

namespace fs = std::filesystem;
using ::facetune::client::testing::ClientTest;
using ::facetune::client::testing::Faces;
using ::facetune::client::testing::kRawMm;
using ::facetune::client::testing::kWireMm;
using ::facetune::client::testing::MaxDiff;
using ::facetune::client::testing::ReadBack;
using ::testing::HasSubstr;

// --------------------------------------------------------------------------
// models

TEST_F(ClientTest, ModelsListsEveryVersionNewestFirst) {
  FaceTuneClient client = MakeClient();
  std::ostringstream out;
  ASSERT_TRUE(RunModels(client, {}, out).ok());
  const std::string text = out.str();
  EXPECT_THAT(text, HasSubstr("NAME"));
  const size_t v3 = text.find("ict                 3 ");
  const size_t v1 = text.find("ict                 1 ");
  ASSERT_NE(v3, std::string::npos) << text;
  ASSERT_NE(v1, std::string::npos) << text;
  EXPECT_LT(v3, v1);
  EXPECT_THAT(text, HasSubstr("6706"));
  EXPECT_THAT(text, HasSubstr("neutral,smile,jaw_open"));

  ModelsCommand json_command;
  json_command.json = true;
  std::ostringstream json_out;
  ASSERT_TRUE(RunModels(client, json_command, json_out).ok());
  const auto doc = nlohmann::json::parse(json_out.str());
  ASSERT_EQ(doc["models"].size(), 2u);
  EXPECT_EQ(doc["models"][0]["model"]["name"], "ict");
  EXPECT_EQ(doc["models"][0]["vertex_count"], 6706);
}

TEST_F(ClientTest, ModelsDescribesOneAndWritesItsTemplate) {
  FaceTuneClient client = MakeClient();
  ModelsCommand c;
  c.name = "ict";
  c.version = 1;
  c.template_output = Path("template.ply");
  std::ostringstream out;
  ASSERT_TRUE(RunModels(client, c, out).ok());
  EXPECT_THAT(out.str(), HasSubstr("ict version 1"));
  EXPECT_THAT(out.str(), HasSubstr("6706 vertices"));
  EXPECT_THAT(out.str(), HasSubstr("expressions: neutral, smile, jaw_open"));
  const Mesh t = ReadBack(c.template_output);
  EXPECT_EQ(t.num_vertices(), tmpl().num_vertices());
  EXPECT_EQ(t.num_faces(), tmpl().num_faces());
  EXPECT_LT(MaxDiff(t.positions, tmpl().positions), kWireMm);

  c.name = "nope";
  c.template_output.clear();
  const absl::Status s = RunModels(client, c, out);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;
  EXPECT_THAT(s.message(), HasSubstr("GetModel"));
}

// --------------------------------------------------------------------------
// transfer

TEST_F(ClientTest, TransferExpressionMatchesTheModel) {
  FaceTuneClient client = MakeClient();
  TransferCommand c;
  c.input = WriteFace(1, "face.obj");
  c.output = Path("out.ply");
  c.expression = "smile";
  c.output_options.position_bits = 0;
  ASSERT_TRUE(RunTransfer(client, c).ok());
  auto expected = model().Transfer({{Faces()[1]}, StyleFromClass{"smile"}});
  ASSERT_TRUE(expected.ok());
  const Mesh out = ReadBack(c.output);
  EXPECT_LT(MaxDiff(out.positions, expected->faces[0]), kRawMm);
  EXPECT_TRUE(CheckSameTopology(out, tmpl()).ok());
  // The result is not the input: the expression changed something.
  EXPECT_GT(MaxDiff(out.positions, Faces()[1]), 0.1);
}

TEST_F(ClientTest, TransferWritesEveryFormat) {
  FaceTuneClient client(stub_, ClientOptions{});  // 15 bits both ways
  auto expected = model().Transfer({{Faces()[2]}, StyleFromClass{"jaw_open"}});
  ASSERT_TRUE(expected.ok());
  v1::ModelRef ict;
  ict.set_name("ict");
  auto wire_template = client.Template(ict);
  ASSERT_TRUE(wire_template.ok()) << wire_template.status();
  const Triangles& wire_triangles = (*wire_template)->mesh.triangles;
  for (const char* ext : {"obj", "ply", "off", "stl", "drc"}) {
    TransferCommand c;
    c.input = WriteFace(2, absl::StrCat("in.", ext));
    if (std::string(ext) == "stl") {
      // STL inputs carry GetModel's triangle order (see ReadWireMesh).
      Mesh m;
      m.positions = Faces()[2];
      m.triangles = wire_triangles;
      ASSERT_TRUE(WriteMesh(c.input, m).ok());
    }
    c.output = Path(absl::StrCat("out.", ext));
    c.expression = "jaw_open";
    ASSERT_TRUE(RunTransfer(client, c).ok()) << ext;
    const Mesh out = ReadBack(c.output);
    EXPECT_EQ(out.num_vertices(), 6706) << ext;
    EXPECT_EQ(out.num_faces(), tmpl().num_faces()) << ext;
    // Input and output both quantized at 15 bits. An STL input gets its
    // vertex order back from the template's triangles; an STL output, read
    // back, is numbered in order of first appearance, so compare the faces'
    // corners.
    if (std::string(ext) != "stl") {
      EXPECT_LT(MaxDiff(out.positions, expected->faces[0]), 0.05) << ext;
    } else {
      double worst = 0;
      for (int64_t k = 0; k < out.num_faces(); ++k) {
        for (int j = 0; j < 3; ++j) {
          worst = std::max<double>(
              worst, (out.positions.row(out.triangles(k, j)) -
                      expected->faces[0].row(wire_triangles(k, j)))
                         .cwiseAbs()
                         .maxCoeff());
        }
      }
      EXPECT_LT(worst, 0.05);
    }
  }

  // An STL whose triangles are not the template's is refused.
  std::ofstream(Path("tri.obj")) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  Mesh tri = ReadBack(Path("tri.obj"));
  ASSERT_TRUE(WriteMesh(Path("tri.stl"), tri).ok());
  TransferCommand c;
  c.input = Path("tri.stl");
  c.output = Path("x.obj");
  c.expression = "smile";
  const absl::Status s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(s.message(), HasSubstr("STL keeps no vertex order"));
}

TEST_F(ClientTest, TransferStyleMeshAlphaNeutralAndCodes) {
  FaceTuneClient client = MakeClient();
  TransferCommand c;
  c.input = WriteFace(1, "face.obj");
  c.output = Path("out.obj");
  c.style_mesh = WriteFace(4, "style.obj");
  c.alpha = 0.5f;
  c.neutral.face = WriteFace(0, "rest.obj");
  c.output_options.position_bits = 0;
  c.codes_output = Path("codes.json");
  ASSERT_TRUE(RunTransfer(client, c).ok());
  auto expected = model().Transfer({{Faces()[1]},
                                    StyleFromMesh{Faces()[4]},
                                    0.5f,
                                    StyleFromMesh{Faces()[0]}});
  ASSERT_TRUE(expected.ok());
  EXPECT_LT(MaxDiff(ReadBack(c.output).positions, expected->faces[0]), kRawMm);
  auto codes = ReadCodesFile(c.codes_output);
  ASSERT_TRUE(codes.ok()) << codes.status();
  EXPECT_EQ(codes->model.version(), 3);
  ASSERT_EQ(codes->codes.size(), 1u);
  ASSERT_EQ(codes->codes[0].style_size(), model().style_dim());
  for (int k = 0; k < model().style_dim(); ++k) {
    EXPECT_NEAR(codes->codes[0].style(k), expected->codes[0].style[k], 1e-4);
  }

  // A style code from that file gives the same face at alpha 1.
  TransferCommand from_code;
  from_code.input = c.input;
  from_code.output = Path("from_code.obj");
  from_code.style_code = c.codes_output;
  from_code.output_options.position_bits = 0;
  ASSERT_TRUE(RunTransfer(client, from_code).ok());
  EXPECT_LT(MaxDiff(ReadBack(from_code.output).positions, expected->faces[0]),
            kRawMm);
}

TEST_F(ClientTest, TransferAChangeFromTheSourcesNeutral) {
  FaceTuneClient client = MakeClient();
  TransferCommand c;
  c.input = WriteFace(1, "face.obj");
  c.output = Path("out.obj");
  c.style_mesh = WriteFace(4, "style.obj");
  c.style_neutral = WriteFace(6, "style_rest.obj");
  c.support_mm = 0.5f;
  c.output_options.position_bits = 0;
  ASSERT_TRUE(RunTransfer(client, c).ok());
  auto expected = model().Transfer(
      {{Faces()[1]}, StyleFromChange{Faces()[4], Faces()[6], 0.5f}});
  ASSERT_TRUE(expected.ok()) << expected.status();
  EXPECT_LT(MaxDiff(ReadBack(c.output).positions, expected->faces[0]), kRawMm);
  // Not what the style mesh alone gives.
  auto absolute = model().Transfer({{Faces()[1]}, StyleFromMesh{Faces()[4]}});
  ASSERT_TRUE(absolute.ok());
  EXPECT_GT(MaxDiff(absolute->faces[0], expected->faces[0]), 1e-3);
  // --style-neutral needs --style-mesh.
  c.style_mesh.clear();
  c.expression = "smile";
  const absl::Status s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(s.message(), HasSubstr("--style-neutral"));
}

TEST_F(ClientTest, TransferErrorsNameTheProblem) {
  FaceTuneClient client = MakeClient();
  TransferCommand c;
  c.input = WriteFace(1, "face.obj");
  c.output = Path("out.obj");
  c.expression = "no_such_class";
  absl::Status s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;
  EXPECT_THAT(s.message(), HasSubstr("Transfer: "));
  EXPECT_THAT(s.message(), HasSubstr("no_such_class"));
  EXPECT_FALSE(fs::exists(c.output));

  c.expression = "smile";
  c.style_mesh = c.input;
  s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(s.message(), HasSubstr("exactly one"));

  c.style_mesh.clear();
  c.model.name = "missing-model";
  s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;

  c.model.name = "ict";
  c.input = Path("missing.obj");
  s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;
  EXPECT_THAT(s.message(), HasSubstr("missing.obj"));

  // A mesh of another topology goes as a head to register; this server has
  // no prior, and says so with the template's size.
  std::ofstream(Path("tri.obj")) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  c.input = Path("tri.obj");
  s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition) << s;
  EXPECT_THAT(s.message(), HasSubstr("6706"));
  EXPECT_THAT(s.message(), HasSubstr("--registration-prior"));
}

// --------------------------------------------------------------------------
// encode, decode

TEST_F(ClientTest, EncodeThenDecodeMatchesTheModel) {
  FaceTuneClient client = MakeClient();
  EncodeCommand e;
  e.inputs = {WriteFace(1, "a.obj"), WriteFace(3, "b.ply")};
  e.output = Path("codes.json");
  std::ostringstream unused;
  ASSERT_TRUE(RunEncode(client, e, unused).ok());
  auto file = ReadCodesFile(e.output);
  ASSERT_TRUE(file.ok()) << file.status();
  EXPECT_EQ(file->model.name(), "ict");
  EXPECT_EQ(file->model.version(), 3);
  EXPECT_EQ(file->inputs, e.inputs);
  auto expected = model().Encode({{Faces()[1], Faces()[3]}});
  ASSERT_TRUE(expected.ok());
  ASSERT_EQ(file->codes.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(file->codes[i].content_size(), model().content_dim());
    ASSERT_EQ(file->codes[i].style_size(), model().style_dim());
    for (int k = 0; k < model().content_dim(); ++k) {
      EXPECT_NEAR(file->codes[i].content(k), (*expected)[i].content[k], 1e-4);
    }
  }

  // To stdout.
  e.output = "-";
  std::ostringstream out;
  ASSERT_TRUE(RunEncode(client, e, out).ok());
  EXPECT_THAT(out.str(), HasSubstr("\"content\""));

  DecodeCommand d;
  d.codes = Path("codes.json");
  d.outputs = {Path("a_out.obj"), Path("b_out.drc")};
  ASSERT_TRUE(RunDecode(client, d).ok());
  auto decoded = model().Decode({*expected});
  ASSERT_TRUE(decoded.ok());
  EXPECT_LT(MaxDiff(ReadBack(d.outputs[0]).positions, (*decoded)[0]), kWireMm);
  EXPECT_LT(MaxDiff(ReadBack(d.outputs[1]).positions, (*decoded)[1]), kWireMm);

  d.outputs.pop_back();
  const absl::Status s = RunDecode(client, d);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(s.message(), HasSubstr("holds 2 codes but 1 output"));
}

TEST_F(ClientTest, CodesFileErrorsNameTheFile) {
  std::ofstream(Path("bad.json"))
      << R"({"codes": [{"content": [1], "style": "x"}]})";
  auto r = ReadCodesFile(Path("bad.json"));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("bad.json"));
  EXPECT_THAT(r.status().message(), HasSubstr("codes[0]"));
  std::ofstream(Path("notjson.json")) << "{";
  EXPECT_FALSE(ReadCodesFile(Path("notjson.json")).ok());
}

// --------------------------------------------------------------------------
// neutralize, interpolate, rig

TEST_F(ClientTest, NeutralizeMatchesTheModel) {
  FaceTuneClient client = MakeClient();
  NeutralizeCommand c;
  c.input = WriteFace(5, "face.off");
  c.output = Path("neutral.obj");
  c.output_options.position_bits = 0;
  ASSERT_TRUE(RunNeutralize(client, c).ok());
  auto expected = model().Neutralize({{Faces()[5]}});
  ASSERT_TRUE(expected.ok());
  EXPECT_LT(MaxDiff(ReadBack(c.output).positions, (*expected)[0]), kRawMm);

  c.neutral.face = WriteFace(0, "rest.obj");
  c.output = Path("neutral2.obj");
  ASSERT_TRUE(RunNeutralize(client, c).ok());
  auto with_face =
      model().Neutralize({{Faces()[5]}, StyleFromMesh{Faces()[0]}});
  ASSERT_TRUE(with_face.ok());
  EXPECT_LT(MaxDiff(ReadBack(c.output).positions, (*with_face)[0]), kRawMm);
}

TEST_F(ClientTest, InterpolateWritesOneFacePerT) {
  FaceTuneClient client = MakeClient();
  InterpolateCommand c;
  c.start = WriteFace(1, "a.obj");
  c.end = WriteFace(2, "b.obj");
  c.space = "style";
  c.t = {0.0f, 0.5f, 1.0f};
  c.output_dir = Path("interp");
  c.format = "ply";
  c.output_options.position_bits = 0;
  std::vector<std::string> written;
  ASSERT_TRUE(RunInterpolate(client, c, &written).ok());
  ASSERT_EQ(written.size(), 3u);
  EXPECT_EQ(fs::path(written[1]).filename(), "001.ply");
  auto expected = model().Interpolate(
      {Faces()[1], Faces()[2], c.t, InterpolationSpace::kStyle});
  ASSERT_TRUE(expected.ok());
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(MaxDiff(ReadBack(written[i]).positions, (*expected)[i]), kRawMm);
  }

  // A codes file as the start gives the same faces.
  EncodeCommand e;
  e.inputs = {c.start};
  e.output = Path("a.json");
  std::ostringstream unused;
  ASSERT_TRUE(RunEncode(client, e, unused).ok());
  c.start = e.output;
  c.output_dir = Path("interp2");
  written.clear();
  ASSERT_TRUE(RunInterpolate(client, c, &written).ok());
  EXPECT_LT(MaxDiff(ReadBack(written[2]).positions, (*expected)[2]), 1e-2);

  c.space = "sideways";
  EXPECT_EQ(RunInterpolate(client, c).code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(ClientTest, RigWritesEveryClassAndAManifest) {
  FaceTuneClient client = MakeClient();
  RigCommand c;
  c.input = WriteFace(1, "avatar.obj");
  c.output_dir = Path("rig");
  c.output_options.position_bits = 0;
  ASSERT_TRUE(RunRig(client, c).ok());
  auto expected = model().GenerateRig({Faces()[1]});
  ASSERT_TRUE(expected.ok());
  const std::vector<std::string> names = {"neutral", "smile", "jaw_open"};
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string file = Path("rig/" + names[i] + ".obj");
    EXPECT_LT(MaxDiff(ReadBack(file).positions, (*expected)[i]), kRawMm)
        << names[i];
  }
  std::ifstream in(Path("rig/rig.json"));
  const auto manifest = nlohmann::json::parse(in);
  EXPECT_EQ(manifest["model"]["version"], 3);
  EXPECT_EQ(manifest["base"], "neutral.obj");
  ASSERT_EQ(manifest["shapes"].size(), 3u);
  EXPECT_EQ(manifest["shapes"][1]["expression"], "smile");
  EXPECT_EQ(manifest["shapes"][1]["file"], "smile.obj");

  // Selected classes at half intensity, as .drc.
  c.expressions = {"jaw_open"};
  c.alpha = 0.5f;
  c.format = "drc";
  c.output_dir = Path("rig2");
  ASSERT_TRUE(RunRig(client, c).ok());
  auto half = model().GenerateRig({Faces()[1], {"jaw_open"}, 0.5f});
  ASSERT_TRUE(half.ok());
  EXPECT_LT(MaxDiff(ReadBack(Path("rig2/jaw_open.drc")).positions, (*half)[0]),
            kWireMm);
  EXPECT_FALSE(fs::exists(Path("rig2/smile.drc")));

  c.expressions = {"frown"};
  c.output_dir = Path("rig3");
  const absl::Status s = RunRig(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;
  EXPECT_FALSE(fs::exists(Path("rig3/rig.json")));
}

}  // namespace
}  // namespace facetune::client
