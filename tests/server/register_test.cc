// facetune.v1 Register over real gRPC (loopback) against the real service
// with the ICT identity prior: a head of another vertex order, unit and
// pose is registered; Transfer, Neutralize and GenerateRig answer on that
// head (UserMesh); bad inputs get their codes.
#include <grpcpp/grpcpp.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "core/data/ict_synth.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/gltf_rig.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/server/server_test_util.h"
#include "tests/testing/test_data.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::StartTestServerOrDie;
using ::facetune::server::testing::TestServer;
using ::facetune::server::testing::TestServerOptions;
using ::testing::HasSubstr;

const IctModel& Prior() {
  static const IctModel* m = [] {
    auto model = LoadIctModel(::facetune::testing::IctDataDir(), 2);
    EXPECT_TRUE(model.ok()) << model.status();
    return new IctModel(*std::move(model));
  }();
  return *m;
}

// ICT's identity 3 as a user's head: vertices reversed, in metres, rotated.
Mesh UserHead(std::vector<int>* order) {
  const Mesh& n = Prior().neutral;
  const Positions face = n.positions + 1.5f * Prior().identity_modes[3];
  const int64_t v = face.rows();
  order->resize(v);
  std::iota(order->rbegin(), order->rend(), 0);  // user j = template v-1-j
  Mesh m;
  m.positions.resize(v, 3);
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (int64_t j = 0; j < v; ++j) {
    const Eigen::Vector3d p = face.row((*order)[j]).transpose().cast<double>();
    m.positions.row(j) = (0.001 * (r * p)).transpose().cast<float>();
  }
  m.triangles.resize(n.num_faces(), 3);
  for (int64_t f = 0; f < n.num_faces(); ++f) {
    for (int c = 0; c < 3; ++c) m.triangles(f, c) = v - 1 - n.triangles(f, c);
  }
  return m;
}

v1::Mesh Full(const Mesh& m) {
  DracoEncodeOptions o;
  o.method = m.num_faces() > 0 ? DracoMethod::kSequential
                               : DracoMethod::kPositionsOnly;  // a cloud
  o.position_bits = 0;
  auto bytes = EncodeDraco(m, o);
  EXPECT_TRUE(bytes.ok()) << bytes.status();
  v1::Mesh out;
  out.set_draco(bytes.ok() ? *bytes : "");
  return out;
}

TEST(RegisterTest, RegistersAHeadOfAnotherOrderUnitAndPose) {
  TestServerOptions o;
  o.server.service.registration_prior =
      std::make_shared<const IctModel>(Prior());
  TestServer h = StartTestServerOrDie(o);
  std::vector<int> order;
  const Mesh head = UserHead(&order);
  v1::RegisterRequest req;
  req.mutable_model()->set_name("ict");
  *req.mutable_head() = Full(head);
  req.mutable_output()->set_position_bits(0);
  grpc::ClientContext c;
  v1::RegisterResponse resp;
  const grpc::Status st = h.stub->Register(&c, req, &resp);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_NEAR(resp.to_user().scale(), 0.001, 2e-5);
  ASSERT_EQ(resp.to_user().rotation_size(), 9);
  EXPECT_LT(resp.residual_mean_mm(), 0.05);
  EXPECT_GT(resp.inlier_fraction(), 0.8);
  ASSERT_EQ(resp.triangle_size(), head.num_vertices());
  ASSERT_EQ(resp.barycentric_size(), 3 * head.num_vertices());
  auto face = DecodeDraco(resp.face().draco());
  ASSERT_TRUE(face.ok()) << face.status();
  ASSERT_EQ(face->num_vertices(), 6706);
  // In the template's frame, template vertex i is the user's order^-1(i).
  const Positions truth =
      Prior().neutral.positions + 1.5f * Prior().identity_modes[3];
  EXPECT_LT((face->positions - truth).rowwise().norm().mean(), 0.3);

  // Bad input: a point cloud, landmarks of the wrong size, not a face.
  v1::RegisterRequest cloud = req;
  *cloud.mutable_head() = Full(Mesh{head.positions, {}});
  grpc::ClientContext c2;
  EXPECT_EQ(h.stub->Register(&c2, cloud, &resp).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::RegisterRequest marks = req;
  marks.add_landmarks(1.0f);
  grpc::ClientContext c3;
  const grpc::Status bad = h.stub->Register(&c3, marks, &resp);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(bad.error_message(), HasSubstr("landmarks: 1 floats"));
}

TEST(RegisterTest, WithoutAPriorItIsAFailedPrecondition) {
  TestServer h = StartTestServerOrDie();
  std::vector<int> order;
  v1::RegisterRequest req;
  req.mutable_model()->set_name("ict");
  *req.mutable_head() = Full(UserHead(&order));
  grpc::ClientContext c;
  v1::RegisterResponse resp;
  const grpc::Status st = h.stub->Register(&c, req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(st.error_message(), HasSubstr("--registration-prior"));
}

TestServerOptions WithPrior() {
  TestServerOptions o;
  o.server.service.registration_prior =
      std::make_shared<const IctModel>(Prior());
  return o;
}

Positions DecodePositions(const v1::Mesh& m) {
  auto d = DecodeDraco(m.draco());
  EXPECT_TRUE(d.ok()) << d.status();
  return d.ok() ? d->positions : Positions();
}

// What the template result `out` of the registered face `reg` says the
// user's mesh should be: each user vertex j (on template vertex order[j])
// moved by the template displacement, into the user's frame.
Positions Expected(const Mesh& head, const std::vector<int>& order,
                   const v1::RegisterResponse& reg, const Positions& registered,
                   const Positions& out) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = reg.to_user().rotation(i);
  const Eigen::Matrix3d a = reg.to_user().scale() * r;
  Positions e = head.positions;
  for (int64_t j = 0; j < e.rows(); ++j) {
    const Eigen::Vector3d d = (out.row(order[j]) - registered.row(order[j]))
                                  .transpose()
                                  .cast<double>();
    e.row(j) += (a * d).transpose().cast<float>();
  }
  return e;
}

class UserMeshTest : public ::testing::Test {
 protected:
  void SetUp() override {
    head_ = UserHead(&order_);
    v1::RegisterRequest req;
    req.mutable_model()->set_name("ict");
    *req.mutable_head() = Full(head_);
    req.mutable_output()->set_position_bits(0);
    grpc::ClientContext c;
    const grpc::Status st = h_.stub->Register(&c, req, &reg_);
    ASSERT_TRUE(st.ok()) << st.error_message();
    registered_ = DecodePositions(reg_.face());
  }
  v1::UserMesh User(bool with_registration) const {
    v1::UserMesh u;
    *u.mutable_head() = Full(head_);
    if (with_registration) *u.mutable_registration() = reg_;
    return u;
  }
  v1::TransferRequest Smile() const {
    v1::TransferRequest req;
    req.mutable_model()->set_name("ict");
    req.mutable_style()->set_expression("smile");
    req.mutable_output()->set_position_bits(0);
    return req;
  }

  TestServer h_ = StartTestServerOrDie(WithPrior());
  std::vector<int> order_;
  Mesh head_;
  v1::RegisterResponse reg_;
  Positions registered_;
};

TEST_F(UserMeshTest, TransferAnswersOnTheUsersMeshInItsOrderAndFrame) {
  v1::TransferRequest req = Smile();
  *req.add_contents() = reg_.face();  // the same face, template topology
  *req.add_user_contents() = User(/*with_registration=*/false);
  grpc::ClientContext c;
  v1::TransferResponse resp;
  const grpc::Status st = h_.stub->Transfer(&c, req, &resp);
  ASSERT_TRUE(st.ok()) << st.error_message();
  ASSERT_EQ(resp.meshes_size(), 1);
  ASSERT_EQ(resp.user_meshes_size(), 1);
  const Positions out = DecodePositions(resp.meshes(0));
  const Positions user = DecodePositions(resp.user_meshes(0));
  ASSERT_EQ(user.rows(), head_.num_vertices());
  const Positions expected = Expected(head_, order_, reg_, registered_, out);
  // Metres: the smile moves the face by millimetres, the carry is within
  // 0.02 mm of the template's own answer.
  const double moved = (user - head_.positions).rowwise().norm().mean();
  EXPECT_GT(moved, 2e-4);
  EXPECT_LT((user - expected).rowwise().norm().mean(), 2e-5);

  // The registration sent back gives the same mesh as registering here, up
  // to its float32 weights (1e-4 mm).
  v1::TransferRequest again = Smile();
  *again.add_user_contents() = User(/*with_registration=*/true);
  grpc::ClientContext c2;
  v1::TransferResponse resp2;
  ASSERT_TRUE(h_.stub->Transfer(&c2, again, &resp2).ok());
  ASSERT_EQ(resp2.user_meshes_size(), 1);
  EXPECT_LT(
      (DecodePositions(resp2.user_meshes(0)) - user).cwiseAbs().maxCoeff(),
      1e-7);
}

TEST_F(UserMeshTest, NeutralizeAndGenerateRigAnswerOnTheUsersMesh) {
  v1::NeutralizeRequest n;
  n.mutable_model()->set_name("ict");
  *n.add_meshes() = reg_.face();
  *n.add_user_meshes() = User(/*with_registration=*/true);
  n.mutable_output()->set_position_bits(0);
  grpc::ClientContext c;
  v1::NeutralizeResponse nr;
  ASSERT_TRUE(h_.stub->Neutralize(&c, n, &nr).ok());
  ASSERT_EQ(nr.user_meshes_size(), 1);
  const Positions expected =
      Expected(head_, order_, reg_, registered_, DecodePositions(nr.meshes(0)));
  EXPECT_LT(
      (DecodePositions(nr.user_meshes(0)) - expected).rowwise().norm().mean(),
      2e-5);

  v1::GenerateRigRequest rig;
  rig.mutable_model()->set_name("ict");
  *rig.mutable_user_face() = User(/*with_registration=*/true);
  rig.mutable_output()->set_full_mesh(true);
  rig.mutable_output()->set_position_bits(0);
  grpc::ClientContext c2;
  v1::GenerateRigResponse rr;
  const grpc::Status st = h_.stub->GenerateRig(&c2, rig, &rr);
  ASSERT_TRUE(st.ok()) << st.error_message();
  ASSERT_EQ(rr.shapes_size(), 3);
  for (const v1::RigShape& shape : rr.shapes()) {
    auto m = DecodeDraco(shape.mesh().draco());
    ASSERT_TRUE(m.ok()) << m.status();
    EXPECT_EQ(m->num_vertices(), head_.num_vertices());
    EXPECT_EQ(m->num_faces(), head_.num_faces());  // the user's triangles
  }
  rig.mutable_glb();
  grpc::ClientContext c3;
  ASSERT_TRUE(h_.stub->GenerateRig(&c3, rig, &rr).ok());
  EXPECT_EQ(rr.glb().substr(0, 4), "glTF");

  // With the head's corner UVs: TEXCOORD_0, one seam (triangle 0's corners
  // get a UV no other corner has: three more vertices).
  for (int64_t k = 0; k < 3 * head_.num_faces(); ++k) {
    const int32_t v = head_.triangles.data()[k];
    const bool seam = k < 3;
    rig.mutable_user_face()->add_corner_uvs(seam ? 0.9f : 0.001f * (v % 500));
    rig.mutable_user_face()->add_corner_uvs(seam ? 0.9f : 0.002f * (v / 500));
  }
  grpc::ClientContext c4;
  ASSERT_TRUE(h_.stub->GenerateRig(&c4, rig, &rr).ok());
  absl::StatusOr<DecodedRig> decoded = DecodeRigGlb(rr.glb());
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->base.num_vertices(), head_.num_vertices() + 3);
  ASSERT_EQ(decoded->uvs.rows(), decoded->base.num_vertices());
  ASSERT_EQ(decoded->base.num_faces(), head_.num_faces());
  float worst = 0;
  for (int64_t k = 0; k < 3 * head_.num_faces(); ++k) {
    const int32_t v = head_.triangles.data()[k];
    const int32_t g = decoded->base.triangles.data()[k];
    const Eigen::RowVector2f want =
        k < 3 ? Eigen::RowVector2f(0.9f, 0.9f)
              : Eigen::RowVector2f(0.001f * (v % 500), 0.002f * (v / 500));
    worst = std::max(worst, (decoded->uvs.row(g) - want).cwiseAbs().maxCoeff());
    // A copy sits where its vertex does.
    worst = std::max(
        worst, (decoded->base.positions.row(g) - decoded->base.positions.row(v))
                   .cwiseAbs()
                   .maxCoeff());
  }
  EXPECT_LT(worst, 1e-6);
}

TEST_F(UserMeshTest, BadUserMeshesGetClearErrors) {
  const auto transfer = [&](const v1::UserMesh& u) {
    v1::TransferRequest req = Smile();
    *req.add_user_contents() = u;
    grpc::ClientContext c;
    v1::TransferResponse resp;
    return h_.stub->Transfer(&c, req, &resp);
  };
  v1::UserMesh short_reg = User(true);
  short_reg.mutable_registration()->mutable_triangle()->RemoveLast();
  grpc::Status st = transfer(short_reg);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("user_contents[0].registration"));
  v1::UserMesh bad_triangle = User(true);
  bad_triangle.mutable_registration()->set_triangle(5, 1 << 20);
  st = transfer(bad_triangle);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("user vertex 5"));
  v1::UserMesh cloud = User(false);
  *cloud.mutable_head() = Full(Mesh{head_.positions, {}});
  EXPECT_EQ(transfer(cloud).error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  v1::UserMesh odd_uvs = User(true);
  odd_uvs.add_corner_uvs(0.5f);
  st = transfer(odd_uvs);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("user_contents[0]: corner UVs"));
  v1::UserMesh short_uvs = User(true);
  short_uvs.add_corner_uvs(0.5f);
  short_uvs.add_corner_uvs(0.5f);
  st = transfer(short_uvs);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("one per corner"));

  v1::GenerateRigRequest both;
  both.mutable_model()->set_name("ict");
  *both.mutable_face() = reg_.face();
  *both.mutable_user_face() = User(true);
  grpc::ClientContext c;
  v1::GenerateRigResponse rr;
  st = h_.stub->GenerateRig(&c, both, &rr);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("not both"));

  v1::TransferRequest many = Smile();
  for (int i = 0; i < 17; ++i) *many.add_user_contents() = short_reg;
  grpc::ClientContext c2;
  v1::TransferResponse resp;
  st = h_.stub->Transfer(&c2, many, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("at most 16"));
}

TEST(UserMeshNoPriorTest, RegisteringInTheCallNeedsAPrior) {
  TestServer h = StartTestServerOrDie();
  std::vector<int> order;
  v1::NeutralizeRequest req;
  req.mutable_model()->set_name("ict");
  *req.add_user_meshes()->mutable_head() = Full(UserHead(&order));
  grpc::ClientContext c;
  v1::NeutralizeResponse resp;
  const grpc::Status st = h.stub->Neutralize(&c, req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(st.error_message(), HasSubstr("--registration-prior"));
}

}  // namespace
}  // namespace facetune::server
