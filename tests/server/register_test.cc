// facetune.v1 Register over real gRPC (loopback) against the real service
// with the ICT identity prior: a head of another vertex order, unit and
// pose is registered; bad inputs get their codes.
#include <grpcpp/grpcpp.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "core/data/ict_synth.h"
#include "core/mesh/draco_codec.h"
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

}  // namespace
}  // namespace facetune::server
