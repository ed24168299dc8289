#include "core/mesh/mesh_io.h"

#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "core/util/file.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

using ::testing::HasSubstr;

std::string Tmp(const std::string& name) {
  return testing::TempDir() + "/" + name;
}

std::string WriteText(const std::string& name, const std::string& text) {
  const std::string path = Tmp(name);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// Formats that keep vertex order, unreferenced vertices and exact floats.
class ExactFormatTest : public ::testing::TestWithParam<std::string> {};

TEST_P(ExactFormatTest, IctRoundTripIsBitExact) {
  for (const std::string& src :
       {std::string("neutral.obj"), std::string("expression/jawOpen.obj"),
        std::string("identity/identity000.obj")}) {
    auto mesh = ReadMesh(testing::IctDataDir() + "/" + src);
    ASSERT_TRUE(mesh.ok()) << mesh.status();
    ASSERT_EQ(mesh->num_vertices(), 6706);
    ASSERT_EQ(mesh->num_faces(), 13120);
    const std::string path = Tmp("roundtrip." + GetParam());
    ASSERT_TRUE(WriteMesh(path, *mesh).ok());
    auto back = ReadMesh(path);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_TRUE(MeshesEqual(*mesh, *back)) << src << " via " << GetParam();
  }
}

TEST_P(ExactFormatTest, AsciiRoundTripIsBitExact) {
  const Mesh& ict = testing::IctNeutral();
  WriteMeshOptions ascii;
  ascii.binary = false;
  const std::string path = Tmp("ascii." + GetParam());
  ASSERT_TRUE(WriteMesh(path, ict, ascii).ok());
  auto back = ReadMesh(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(MeshesEqual(ict, *back));
}

TEST_P(ExactFormatTest, KeepsUnreferencedVerticesAndOrder) {
  Mesh m;
  m.positions.resize(5, 3);
  m.positions << 9.5f, 0, 0, 1, 2, 3, 0.1f, 0.2f, 0.3f, -7, 8, 1e-7f, 4,
      -9.54879761e-06f, 123456.789f;
  m.triangles.resize(1, 3);
  m.triangles << 3, 1, 2;  // vertices 0 and 4 unreferenced
  const std::string path = Tmp("unref." + GetParam());
  ASSERT_TRUE(WriteMesh(path, m).ok());
  auto back = ReadMesh(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(MeshesEqual(m, *back));
}

INSTANTIATE_TEST_SUITE_P(Formats, ExactFormatTest,
                         ::testing::Values("obj", "ply", "off"));

TEST(MeshIoTest, DracoFileRoundTripKeepsOrderWithinQuantization) {
  const Mesh& ict = testing::IctNeutral();
  const std::string path = Tmp("ict.drc");
  ASSERT_TRUE(WriteMesh(path, ict).ok());
  auto back = ReadMesh(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->num_vertices(), ict.num_vertices());
  EXPECT_LE(MaxVertexDistance(ict.positions, back->positions), 0.01);
}

TEST(MeshIoTest, DracoFileKeepsDegenerateFacesWhenAllowed) {
  Mesh m;
  m.positions.resize(4, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 9, 9, 9;
  m.triangles.resize(2, 3);
  m.triangles << 0, 1, 2, 2, 2, 1;
  const std::string path = Tmp("degenerate.drc");
  ASSERT_TRUE(WriteMesh(path, m).ok());
  EXPECT_THAT(std::string(ReadMesh(path).status().message()),
              HasSubstr("degenerate"));
  ReadMeshOptions lax;
  lax.validate.reject_degenerate_faces = false;
  auto back = ReadMesh(path, lax);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->triangles, m.triangles);
  EXPECT_EQ(back->num_vertices(), 4);
}

TEST(MeshIoTest, StlKeepsTrianglesAsASoup) {
  const Mesh& ict = testing::IctNeutral();
  for (bool binary : {true, false}) {
    WriteMeshOptions opt;
    opt.binary = binary;
    const std::string path = Tmp(binary ? "b.stl" : "a.stl");
    ASSERT_TRUE(WriteMesh(path, ict, opt).ok());
    auto back = ReadMesh(path);
    ASSERT_TRUE(back.ok()) << back.status();
    ASSERT_EQ(back->num_faces(), ict.num_faces());
    // Same triangles in the same order, corner by corner, as points.
    for (int64_t f = 0; f < ict.num_faces(); f += 97) {
      for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(back->positions.row(back->triangles(f, k)),
                  ict.positions.row(ict.triangles(f, k)))
            << "face " << f;
      }
    }
  }
}

TEST(MeshIoTest, QuadsAreFanTriangulatedInEveryReader) {
  const std::string obj =
      WriteText("quad.obj",
                "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 2 0\nf 1 2 3 4\n"
                "f 4 3 5\n");
  const std::string off =
      WriteText("quad.off",
                "OFF\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 2 0\n"
                "4 0 1 2 3\n3 3 2 4\n");
  const std::string ply = WriteText(
      "quad.ply",
      "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\n"
      "property float y\nproperty float z\nelement face 2\n"
      "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n"
      "1 1 0\n0 1 0\n0.5 2 0\n4 0 1 2 3\n3 3 2 4\n");
  Triangles expected(3, 3);
  expected << 0, 1, 2, 0, 2, 3, 3, 2, 4;
  for (const std::string& path : {obj, off, ply}) {
    auto m = ReadMesh(path);
    ASSERT_TRUE(m.ok()) << path << ": " << m.status();
    EXPECT_EQ(m->triangles, expected) << path;
    EXPECT_EQ(m->num_vertices(), 5);
  }
}

TEST(MeshIoTest, IctQuadsMatchTheDocumentedTriangulation) {
  // ICT's first quad is "f 874 12 871 873" (1-based).
  const Mesh& ict = testing::IctNeutral();
  EXPECT_EQ(ict.triangles.row(0), Eigen::RowVector3i(873, 11, 870));
  EXPECT_EQ(ict.triangles.row(1), Eigen::RowVector3i(873, 870, 872));
}

TEST(MeshIoTest, MissingFileIsNotFound) {
  auto m = ReadMesh(Tmp("does-not-exist.obj"));
  EXPECT_EQ(m.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(m.status().message(), HasSubstr("no such file"));
}

TEST(MeshIoTest, UnsupportedExtension) {
  const std::string path = WriteText("mesh.fbx", "whatever");
  auto m = ReadMesh(path);
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(m.status().message(),
              HasSubstr("unsupported mesh file extension"));
  EXPECT_FALSE(WriteMesh(Tmp("out.xyz"), testing::IctNeutral()).ok());
}

TEST(MeshIoTest, EmptyFilesAreRejected) {
  for (const char* ext : {"obj", "ply", "off", "stl", "drc"}) {
    const std::string path = WriteText(std::string("empty.") + ext, "");
    auto m = ReadMesh(path);
    EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument) << ext;
    EXPECT_THAT(m.status().message(), HasSubstr("is empty")) << ext;
  }
}

TEST(MeshIoTest, TruncatedObjIsRejectedOrValid) {
  auto text = ReadFileToString(testing::IctDataDir() + "/neutral.obj");
  ASSERT_TRUE(text.ok());
  // Cut in the middle of the face list: the faces read reference vertices that
  // exist, so the result must be a valid prefix, or an error.
  for (double frac : {0.1, 0.5, 0.77, 0.95}) {
    const std::string path = WriteText(
        "trunc.obj", text->substr(0, static_cast<size_t>(text->size() * frac)));
    auto m = ReadMesh(path);
    if (m.ok()) {
      EXPECT_LT(m->num_faces(), 13120);
      EXPECT_TRUE(ValidateMesh(*m).ok());
    } else {
      EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
    }
  }
  // Faces before all their vertices: index out of range.
  const std::string bad = WriteText("oor.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n");
  auto m = ReadMesh(bad);
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(m.status().message(), HasSubstr("outside [0, 2)"));
}

TEST(MeshIoTest, NanCoordinatesAreRejected) {
  const std::string path =
      WriteText("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
  auto m = ReadMesh(path);
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(m.status().message()),
              HasSubstr("vertex 1 has a non-finite coordinate"));
  // A coordinate that is not a number names its line.
  m = ReadMesh(WriteText("bad.obj", "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n"));
  EXPECT_THAT(std::string(m.status().message()),
              HasSubstr("bad.obj:2: bad vertex"));
  // OFF goes through OpenMesh, whose stream goes astray after the bad token;
  // what it reads then fails validation.
  m = ReadMesh(
      WriteText("bad.off", "OFF\n3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n"));
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  const std::string inf =
      WriteText("inf.off", "OFF\n3 1 0\n0 0 0\ninf 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_FALSE(ReadMesh(inf).ok());
  // A binary PLY carries the NaN bit pattern itself.
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
      "property float x\nproperty float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  const float xyz[9] = {0, 0, 0, std::numeric_limits<float>::quiet_NaN(), 0, 0,
                        0, 1, 0};
  ply.append(reinterpret_cast<const char*>(xyz), sizeof(xyz));
  const int32_t face[3] = {0, 1, 2};
  ply.push_back(3);
  ply.append(reinterpret_cast<const char*>(face), sizeof(face));
  m = ReadMesh(WriteText("nan.ply", ply));
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(m.status().message()),
              HasSubstr("vertex 1 has a non-finite coordinate"));
}

TEST(MeshIoTest, IndexOutOfRangeInPlyAndOff) {
  const std::string off =
      WriteText("oor.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
  auto m = ReadMesh(off);
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  const std::string ply = WriteText(
      "oor.ply",
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n"
      "0 1 0\n3 0 1 99\n");
  m = ReadMesh(ply);
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(m.status().message(), HasSubstr("references vertex 99"));
}

TEST(MeshIoTest, GarbageAndLyingPlyHeaders) {
  EXPECT_FALSE(
      ReadMesh(WriteText("garbage.ply", std::string(4096, '\x9c'))).ok());
  EXPECT_FALSE(
      ReadMesh(WriteText("noend.ply", "ply\nformat ascii 1.0\n")).ok());
  // A binary PLY that declares 2^31 vertices in a tiny file.
  const std::string huge = WriteText(
      "huge.ply",
      "ply\nformat binary_little_endian 1.0\nelement vertex 2147483647\n"
      "property float x\nproperty float y\nproperty float z\nend_header\n"
      "0123456789ab");
  auto m = ReadMesh(huge);
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(m.status().message(), HasSubstr("truncated file or bad counts"));
  // A real binary PLY cut in half.
  const std::string full = Tmp("full.ply");
  ASSERT_TRUE(WriteMesh(full, testing::IctNeutral()).ok());
  auto bytes = ReadFileToString(full);
  ASSERT_TRUE(bytes.ok());
  m = ReadMesh(WriteText("half.ply", bytes->substr(0, bytes->size() / 2)));
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(MeshIoTest, LyingOffAndStlHeaders) {
  auto m = ReadMesh(WriteText("huge.off", "OFF\n2000000000 1 0\n0 0 0\n"));
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  std::string stl(84, '\0');
  stl[80] = '\xff';
  stl[81] = '\xff';
  stl[82] = '\xff';
  stl[83] = '\x0f';
  m = ReadMesh(WriteText("huge.stl", stl + std::string(100, '\1')));
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(MeshIoTest, WriteIsAtomicAndLeavesNoTemporary) {
  const std::string dir = testing::TempDir() + "/atomic";
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(WriteMesh(dir + "/a.ply", testing::IctNeutral()).ok());
  ASSERT_TRUE(WriteMesh(dir + "/a.drc", testing::IctNeutral()).ok());
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos);
  }
  EXPECT_EQ(files, 2);
  // Writing into a missing directory fails cleanly.
  EXPECT_FALSE(WriteMesh(dir + "/missing/a.obj", testing::IctNeutral()).ok());
}

}  // namespace
}  // namespace facetune
