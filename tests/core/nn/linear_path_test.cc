// The generator's linear paths (GeneratorOptions::linear_path): absent from
// the paper's network, exact as a linear model after InitLinearPath, trained
// with the rest.
#include <torch/torch.h>

#include "core/nn/csr_op.h"
#include "core/nn/facetune_gan.h"
#include "core/topology/hierarchy.h"
#include "core/topology/spiral.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

class LinearPathTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto h = BuildHierarchy(testing::IctNeutral());
    ASSERT_TRUE(h.ok()) << h.status();
    auto sp = ComputeHierarchySpirals(*h);
    ASSERT_TRUE(sp.ok()) << sp.status();
    auto t = MakeNetTopology(*h, *sp);
    ASSERT_TRUE(t.ok()) << t.status();
    topo_ = new std::shared_ptr<const NetTopology>(*t);
  }
  static GeneratorOptions Options(bool linear) {
    GeneratorOptions o;
    o.channels = {8, 8, 8, 16};
    o.hidden = 32;
    o.mapping = {32, 16};
    o.content_dim = 4;
    o.style_dim = 4;
    o.linear_path = linear;
    return o;
  }
  static std::shared_ptr<const NetTopology>* topo_;
};
std::shared_ptr<const NetTopology>* LinearPathTest::topo_ = nullptr;

constexpr int64_t kFlat = 6706 * 3;

TEST_F(LinearPathTest, ThePapersNetworkHasNoLinearPath) {
  Generator paper(*topo_, Options(false));
  EXPECT_TRUE(paper->named_buffers().is_empty());
  EXPECT_EQ(
      paper->InitLinearPath(torch::zeros({1, kFlat}), torch::zeros({1, kFlat}))
          .code(),
      absl::StatusCode::kFailedPrecondition);
  Generator ours(*topo_, Options(true));
  // The linear model is fixed: four buffers, no new parameters.
  EXPECT_EQ(ours->parameters().size(), paper->parameters().size());
  EXPECT_EQ(ours->named_buffers().size(), 4u);
}

TEST_F(LinearPathTest, StartsAsTheExactLinearModel) {
  torch::manual_seed(5);
  Generator g(*topo_, Options(true));
  // Bases: 3 identity and 2 expression directions, not mutually orthogonal
  // (the encoders are the pseudo-inverse, not the transpose).
  const torch::Tensor identity = torch::randn({3, kFlat}) / std::sqrt(kFlat);
  const torch::Tensor expression = torch::randn({2, kFlat}) / std::sqrt(kFlat);
  ASSERT_TRUE(g->InitLinearPath(identity, expression).ok());
  const torch::Tensor a = torch::randn({2, 3}), b = torch::randn({2, 2});
  const torch::Tensor x =
      (a.matmul(identity) + b.matmul(expression)).view({2, 6706, 3});
  torch::NoGradGuard ng;
  const torch::Tensor c = g->content(x), s = g->style(x);
  EXPECT_TRUE(torch::allclose(c.narrow(1, 0, 3), a, 1e-4, 1e-4)) << c << a;
  EXPECT_TRUE(torch::allclose(s.narrow(1, 0, 2), b, 1e-4, 1e-4)) << s << b;
  EXPECT_LT(c.narrow(1, 3, 1).abs().max().item<float>(), 1e-6);  // missing row
  EXPECT_TRUE(torch::allclose(g->decode(c, s), x, 1e-4, 1e-4));
  // Transfer within the bases is offset copying: a's identity, b2's expression.
  const torch::Tensor b2 = torch::randn({2, 2});
  const torch::Tensor y =
      (a.matmul(identity) + b2.matmul(expression)).view({2, 6706, 3});
  const torch::Tensor z =
      (torch::randn({2, 3}).matmul(identity) + b2.matmul(expression))
          .view({2, 6706, 3});
  EXPECT_TRUE(torch::allclose(g->decode(c, g->style(z)), y, 1e-4, 1e-4));
}

TEST_F(LinearPathTest, RejectsBadBasesAndTrainsEveryParameter) {
  torch::manual_seed(6);
  Generator g(*topo_, Options(true));
  EXPECT_EQ(
      g->InitLinearPath(torch::zeros({5, kFlat}), torch::zeros({1, kFlat}))
          .code(),
      absl::StatusCode::kInvalidArgument);  // more rows than content_dim
  EXPECT_EQ(
      g->InitLinearPath(torch::zeros({1, 7}), torch::zeros({1, kFlat})).code(),
      absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      g->InitLinearPath(torch::zeros({2, kFlat}), torch::zeros({1, kFlat}))
          .code(),
      absl::StatusCode::kInvalidArgument);  // degenerate: no inverse
  ASSERT_TRUE(g->InitLinearPath(torch::randn({2, kFlat}) / 100,
                                torch::randn({2, kFlat}) / 100)
                  .ok());
  const torch::Tensor x = torch::randn({2, 6706, 3});
  // Two steps: the zeroed heads get gradients first, then what feeds them.
  torch::optim::SGD opt(g->parameters(), 0.01);
  for (int i = 0; i < 2; ++i) {
    opt.zero_grad();
    (g->decode(g->content(x), g->style(x)) - x).norm(2, 2).mean().backward();
    opt.step();
  }
  for (const auto& p : g->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_GT(p.value().grad().abs().sum().item<float>(), 0.0f) << p.key();
  }
}

TEST_F(LinearPathTest, IdentityFramesStartAtTheLinearModelAndMapOffsets) {
  GeneratorOptions o = Options(true);
  o.identity_frames = true;
  o.identity_frames_level = 2;
  torch::manual_seed(8);
  Generator framed(*topo_, o);
  torch::manual_seed(8);
  Generator plain(*topo_, Options(true));
  // Two parameters more (the frames' weight and bias), nothing else.
  EXPECT_EQ(framed->parameters().size(), plain->parameters().size() + 2);
  const torch::Tensor identity = torch::randn({3, kFlat}) / std::sqrt(kFlat);
  const torch::Tensor expression = torch::randn({2, kFlat}) / std::sqrt(kFlat);
  ASSERT_TRUE(framed->InitLinearPath(identity, expression).ok());
  ASSERT_TRUE(plain->InitLinearPath(identity, expression).ok());
  torch::NoGradGuard ng;
  const torch::Tensor c = torch::randn({2, 4}), s = torch::randn({2, 4});
  // A = 0 at the start: exactly the linear path.
  EXPECT_TRUE(torch::equal(framed->decode(c, s), plain->decode(c, s)));

  // With frames, each vertex's linear expression offset d_v goes through
  // (I + A_v), A up-sampled from level 2 (checked against the reference
  // index_add kernel and an explicit 3x3 product).
  torch::Tensor weight, bias;
  for (const auto& p : framed->named_parameters()) {
    if (p.key() == "frames.weight") weight = p.value();
    if (p.key() == "frames.bias") bias = p.value();
  }
  ASSERT_TRUE(weight.defined() && bias.defined());
  ASSERT_EQ(weight.size(0), (*topo_)->sizes[2] * 9);
  weight.copy_(torch::randn_like(weight) * 0.1);
  bias.copy_(torch::randn_like(bias) * 0.1);
  torch::Tensor a = (c.matmul(weight.t()) + bias).view({2, -1, 9});
  for (int l = 1; l >= 0; --l) a = CsrApplyReference(a, *(*topo_)->up[l]);
  // s has 4 entries but only 2 expression modes (the linear style
  // decoder's last two columns are zero).
  const torch::Tensor d =
      s.narrow(1, 0, 2).matmul(expression).view({2, 6706, 3});
  const torch::Tensor frames = a.view({2, 6706, 3, 3});
  torch::Tensor moved = torch::zeros({2, 6706, 3});
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      moved.select(2, i) += frames.select(3, j).select(2, i) * d.select(2, j);
    }
  }
  const torch::Tensor expected = plain->decode(c, s) + moved;
  EXPECT_TRUE(torch::allclose(framed->decode(c, s), expected, 1e-4, 1e-5));
  EXPECT_GT(
      (framed->decode(c, s) - plain->decode(c, s)).abs().max().item<float>(),
      1e-3);

  // Misconfigurations are refused when the module is built.
  GeneratorOptions no_linear = Options(false);
  no_linear.identity_frames = true;
  EXPECT_THROW(Generator(*topo_, no_linear), c10::Error);
  GeneratorOptions deep = o;
  deep.identity_frames_level = 9;
  EXPECT_THROW(Generator(*topo_, deep), c10::Error);
}

TEST_F(LinearPathTest, DecodeChangeIsTheDifferenceOfTwoDecodes) {
  // decode_change skips the linear path's content term (it cancels) and
  // applies the style and frame terms once to the difference of the codes:
  // the same as two decodes, at batch 1, at batch B, and broadcast from one
  // face to many styles; with and without the linear path and frames.
  for (int config = 0; config < 3; ++config) {
    GeneratorOptions o = Options(config > 0);
    o.identity_frames = config == 2;
    torch::manual_seed(11 + config);
    Generator g(*topo_, o);
    if (config > 0) {
      ASSERT_TRUE(g->InitLinearPath(torch::randn({3, kFlat}) / std::sqrt(kFlat),
                                    torch::randn({2, kFlat}) / std::sqrt(kFlat))
                      .ok());
    }
    torch::NoGradGuard ng;
    for (auto& p : g->parameters()) {
      if (p.abs().max().item<float>() == 0) p.copy_(torch::randn_like(p) * 0.1);
    }
    for (int64_t b : {1, 3}) {
      const torch::Tensor c = torch::randn({b, 4}), to = torch::randn({b, 4}),
                          from = torch::randn({b, 4});
      const torch::Tensor want = g->decode(c, to) - g->decode(c, from);
      const torch::Tensor got = g->decode_change(c, to, from);
      ASSERT_EQ(got.sizes(), want.sizes());
      EXPECT_TRUE(torch::allclose(got, want, 1e-4, 1e-4))
          << config << " " << b << " "
          << (got - want).abs().max().item<float>();
      EXPECT_GT(got.abs().max().item<float>(), 1e-3);
    }
    // One face (content and own style, 1 row) to three styles.
    const torch::Tensor c = torch::randn({1, 4}), from = torch::randn({1, 4}),
                        to = torch::randn({3, 4});
    const torch::Tensor want =
        g->decode(c.expand({3, 4}).contiguous(), to) - g->decode(c, from);
    EXPECT_TRUE(
        torch::allclose(g->decode_change(c, to, from), want, 1e-4, 1e-4))
        << config;
    EXPECT_THROW(g->decode_change(torch::randn({2, 4}), to, from), c10::Error);
  }
}

}  // namespace
}  // namespace facetune
