#include <torch/torch.h>

#include <random>
#include <set>

#include "core/nn/csr_op.h"
#include "core/nn/facetune_gan.h"
#include "core/topology/hierarchy.h"
#include "core/topology/spiral.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

SparseOp RandomOp(int64_t out, int64_t in, int per_row, uint64_t seed) {
  std::mt19937 rng(static_cast<uint32_t>(seed));
  SparseOp op;
  op.out = out;
  op.in = in;
  for (int64_t r = 0; r < out; ++r) {
    std::set<int64_t> cols;
    while (static_cast<int>(cols.size()) < per_row) cols.insert(rng() % in);
    for (int64_t c : cols) {
      op.rows.push_back(r);
      op.cols.push_back(c);
      op.values.push_back(static_cast<float>(rng() % 1000) / 1000.0f);
    }
  }
  return op;
}

TEST(CsrOpTest, ForwardAndBackwardMatchIndexAdd) {
  torch::manual_seed(0);
  auto op = MakeCsr(RandomOp(50, 37, 3, 1));
  ASSERT_TRUE(op.ok());
  torch::Tensor x = torch::randn({4, 37, 5}, torch::requires_grad());
  torch::Tensor y = CsrApply(x, **op);
  torch::Tensor y_ref = CsrApplyReference(x, **op);
  EXPECT_TRUE(torch::allclose(y, y_ref, 1e-5, 1e-6));
  torch::Tensor g = torch::randn_like(y);
  auto gx = torch::autograd::grad({y}, {x}, {g}, /*retain_graph=*/true,
                                  /*create_graph=*/true)[0];
  auto gx_ref = torch::autograd::grad({y_ref}, {x}, {g}, true, true)[0];
  EXPECT_TRUE(torch::allclose(gx, gx_ref, 1e-5, 1e-6));
}

TEST(CsrOpTest, DoubleBackwardForR1) {
  // R1: d/dθ ||d f(x)/dx||^2 with f built on the operator; compare with the
  // index_add reference through a weight that depends on θ.
  torch::manual_seed(1);
  auto op = MakeCsr(RandomOp(20, 30, 2, 2));
  ASSERT_TRUE(op.ok());
  torch::Tensor w = torch::randn({6, 1}, torch::requires_grad());
  torch::Tensor x = torch::randn({3, 30, 6}, torch::requires_grad());
  auto r1 = [&](bool reference) {
    torch::Tensor h =
        reference ? CsrApplyReference(x, **op) : CsrApply(x, **op);
    torch::Tensor f = torch::tanh(h.matmul(w)).sum();
    torch::Tensor gx = torch::autograd::grad({f}, {x}, {}, true, true)[0];
    torch::Tensor penalty = gx.pow(2).sum();
    return torch::autograd::grad({penalty}, {w})[0];
  };
  EXPECT_TRUE(torch::allclose(r1(false), r1(true), 1e-4, 1e-5));
}

TEST(CsrOpTest, SpiralOperatorGathersTheSpiral) {
  Spirals s;
  s.length = 3;
  s.indices.resize(2, 3);
  s.indices << 0, 1, 1, 1, 0, 0;
  auto op = MakeSpiralCsr(s);
  EXPECT_TRUE(op->unit);
  torch::Tensor x = torch::tensor({{10.0f}, {20.0f}}).view({1, 2, 1});
  torch::Tensor y = CsrApply(x, *op).view({-1});
  EXPECT_TRUE(torch::equal(
      y, torch::tensor({10.0f, 20.0f, 20.0f, 20.0f, 10.0f, 10.0f})));
}

TEST(CsrOpTest, RejectsBadOperatorsAndInputs) {
  SparseOp bad = RandomOp(4, 4, 1, 3);
  bad.cols[0] = 9;
  EXPECT_FALSE(MakeCsr(bad).ok());
  auto op = MakeCsr(RandomOp(4, 4, 1, 3));
  EXPECT_THROW(CsrApply(torch::zeros({1, 5, 2}), **op), c10::Error);
}

class GanTest : public ::testing::Test {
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
  static std::shared_ptr<const NetTopology>* topo_;
};
std::shared_ptr<const NetTopology>* GanTest::topo_ = nullptr;

TEST_F(GanTest, ShapesAndGradientsReachEveryParameter) {
  torch::manual_seed(0);
  Generator g(*topo_, GeneratorOptions{});
  Discriminator d(*topo_, DiscriminatorOptions{});
  torch::Tensor x = torch::randn({2, 6706, 3});
  torch::Tensor c = g->content(x), s = g->style(x);
  EXPECT_EQ(c.sizes(), (std::vector<int64_t>{2, 4}));
  EXPECT_EQ(s.sizes(), (std::vector<int64_t>{2, 4}));
  torch::Tensor y = g->decode(c, s);
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{2, 6706, 3}));
  auto [logits, feat] = d(y);
  EXPECT_EQ(logits.sizes(), (std::vector<int64_t>{2, 20}));
  EXPECT_EQ(feat.sizes(), (std::vector<int64_t>{2, 64}));
  ((y - x).norm(2, 2).mean() + logits.mean()).backward();
  for (const auto& p : g->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_GT(p.value().grad().abs().sum().item<float>(), 0.0f) << p.key();
  }
}

TEST_F(GanTest, StyleChangesTheOutputAndIsDeterministic) {
  torch::manual_seed(3);
  Generator g(*topo_, GeneratorOptions{});
  torch::InferenceMode guard;
  torch::Tensor x = torch::randn({1, 6706, 3});
  torch::Tensor c = g->content(x);
  torch::Tensor a = g->decode(c, torch::zeros({1, 4}));
  torch::Tensor b = g->decode(c, torch::ones({1, 4}));
  EXPECT_GT((a - b).abs().max().item<float>(), 0.0f);
  EXPECT_TRUE(torch::equal(a, g->decode(c, torch::zeros({1, 4}))));
}

}  // namespace
}  // namespace facetune

namespace facetune {
namespace {

TEST_F(GanTest, MultiplyFirstEqualsGatherFirst) {
  torch::manual_seed(5);
  const NetTopology& t = **topo_;
  SpiralConvOptions with_sum = ConvAt(t, 1, 32, 8);  // in > out: multiply first
  SpiralConvOptions gather_only = with_sum;
  gather_only.spiral_sum = nullptr;
  SpiralConv a(with_sum), b(gather_only);
  ASSERT_TRUE(a->multiplies_first());
  ASSERT_FALSE(b->multiplies_first());
  {
    torch::NoGradGuard ng;
    for (size_t i = 0; i < a->parameters().size(); ++i) {
      b->parameters()[i].copy_(a->parameters()[i]);
    }
  }
  torch::Tensor x = torch::randn({2, t.sizes[1], 32}, torch::requires_grad());
  torch::Tensor ya = a(x), yb = b(x);
  EXPECT_TRUE(torch::allclose(ya, yb, 1e-4, 1e-5));
  torch::Tensor g = torch::randn_like(ya);
  auto ga = torch::autograd::grad({ya}, {x, a->parameters()[0]}, {g});
  auto gb = torch::autograd::grad({yb}, {x, b->parameters()[0]}, {g});
  EXPECT_TRUE(torch::allclose(ga[0], gb[0], 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(ga[1], gb[1], 1e-3, 1e-4));
}

}  // namespace
}  // namespace facetune

namespace facetune {
namespace {

// Copies a's parameters into b (same architecture).
void CopyParameters(torch::nn::Module& a, torch::nn::Module& b) {
  torch::NoGradGuard ng;
  const auto pa = a.parameters(), pb = b.parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) pb[i].copy_(pa[i]);
}

// SpiralBlock with the sampling folded into the conv (fuse, the default)
// against the literal order: forward, gradients in x and the weight, and
// (for the discriminator's kind of block) the R1 double backward.
struct FuseCase {
  const char* name;
  int64_t level, in, out;
  bool up, down;
  Norm norm;
};

class FusedBlockTest : public GanTest,
                       public ::testing::WithParamInterface<FuseCase> {};

TEST_P(FusedBlockTest, EqualsTheLiteralOrder) {
  const FuseCase& p = GetParam();
  const NetTopology& t = **topo_;
  torch::manual_seed(7);
  SpiralBlockOptions o(ConvAt(t, p.level, p.in, p.out));
  o.norm = p.norm;
  if (p.up) o.up = t.up[p.level];
  if (p.down) o.down = t.down[p.level];
  SpiralBlockOptions literal = o;
  literal.fuse = false;
  SpiralBlock a(o), b(literal);
  CopyParameters(*a, *b);
  const int64_t v_in = p.up ? t.sizes[p.level + 1] : t.sizes[p.level];
  torch::Tensor x = torch::randn({3, v_in, p.in}, torch::requires_grad());
  torch::Tensor mu = torch::randn({3, p.out}), sigma = torch::randn({3, p.out});
  torch::Tensor ya = a(x, mu, sigma), yb = b(x, mu, sigma);
  ASSERT_EQ(ya.sizes(), yb.sizes());
  EXPECT_TRUE(torch::allclose(ya, yb, 1e-4, 1e-5)) << p.name;
  torch::Tensor g = torch::randn_like(ya);
  const torch::Tensor wa = a->parameters()[0], wb = b->parameters()[0];
  auto ga = torch::autograd::grad({ya}, {x, wa}, {g}, true, true);
  auto gb = torch::autograd::grad({yb}, {x, wb}, {g}, true, true);
  EXPECT_TRUE(torch::allclose(ga[0], gb[0], 1e-4, 1e-5)) << p.name;
  // The weight gradient sums over every vertex: compare relative to its
  // scale (float accumulation order differs).
  auto rel = [](const torch::Tensor& u, const torch::Tensor& v) {
    return ((u - v).abs().max() / v.abs().max()).item<float>();
  };
  EXPECT_LT(rel(ga[1], gb[1]), 1e-4) << p.name;
  // R1-style: d/dW of ||d sum(y g) / dx||^2.
  auto r1 = [&](const torch::Tensor& gx, const torch::Tensor& w) {
    return torch::autograd::grad({gx.pow(2).sum()}, {w})[0];
  };
  EXPECT_LT(rel(r1(ga[0], wa), r1(gb[0], wb)), 1e-4) << p.name;
}

INSTANTIATE_TEST_SUITE_P(
    Blocks, FusedBlockTest,
    ::testing::Values(
        FuseCase{"decoder_up_adain", 0, 32, 32, true, false, Norm::kAdaIn},
        FuseCase{"decoder_up_widen", 1, 16, 32, true, false, Norm::kNone},
        FuseCase{"style_down_level0", 0, 3, 32, false, true, Norm::kNone},
        FuseCase{"style_down_narrow", 1, 32, 8, false, true, Norm::kNone},
        FuseCase{"content_down_instance", 1, 32, 32, false, true,
                 Norm::kInstance},
        FuseCase{"up_and_down", 1, 32, 16, true, true, Norm::kNone}),
    [](const ::testing::TestParamInfo<FuseCase>& info) {
      return std::string(info.param.name);
    });

TEST(CsrOpTest, ProductsAndKroneckerMatchDense) {
  auto a = MakeCsr(RandomOp(7, 5, 2, 11));
  auto b = MakeCsr(RandomOp(5, 6, 3, 12));
  ASSERT_TRUE(a.ok() && b.ok());
  auto dense = [](const CsrOperator& op) {
    torch::Tensor eye =
        torch::eye(op.in).unsqueeze(0).contiguous();  // [1, in, in]
    return CsrApply(eye, op).squeeze(0);              // [out, in]
  };
  EXPECT_TRUE(torch::allclose(dense(*MultiplyCsr(**a, **b)),
                              dense(**a).matmul(dense(**b)), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(dense(*KronIdentityCsr(**a, 3)),
                              torch::kron(dense(**a), torch::eye(3)), 1e-6,
                              1e-7));
  Spirals s;
  s.length = 3;
  s.indices.resize(3, 3);
  s.indices << 0, 1, 2, 1, 0, 0, 2, 2, 1;
  EXPECT_TRUE(torch::equal(dense(*SpiralSumFromGather(*MakeSpiralCsr(s), 3)),
                           dense(*MakeSpiralSumCsr(s))));
  EXPECT_TRUE(IsRowSelection(*MakeSpiralCsr(s)));
  EXPECT_FALSE(IsRowSelection(**a));
}

}  // namespace
}  // namespace facetune

namespace facetune {
namespace {

// NormElu (fused) against ELU(AdaIn(...)) / ELU(InstanceNormVertices(...)):
// forward, first-order gradients in x, mu, sigma, and double backward.
TEST(NormEluTest, EqualsTheComposite) {
  torch::manual_seed(9);
  for (const bool ada : {false, true}) {
    for (const int64_t c : {32, 5}) {
      torch::Tensor x = (3 * torch::randn({3, 700, c}) + 1).requires_grad_();
      torch::Tensor mu = torch::randn({3, c}, torch::requires_grad());
      torch::Tensor sigma = torch::randn({3, c}, torch::requires_grad());
      torch::Tensor y = ada ? NormElu(x, mu, sigma) : NormElu(x);
      torch::Tensor ref =
          torch::elu(ada ? AdaIn(x, mu, sigma) : InstanceNormVertices(x));
      EXPECT_TRUE(torch::allclose(y, ref, 1e-4, 1e-5)) << ada << c;
      torch::Tensor g = torch::randn_like(y);
      std::vector<torch::Tensor> in = {x};
      if (ada) in = {x, mu, sigma};
      auto gy = torch::autograd::grad({y}, in, {g}, true, true);
      auto gr = torch::autograd::grad({ref}, in, {g}, true, true);
      for (size_t i = 0; i < in.size(); ++i) {
        EXPECT_TRUE(torch::allclose(gy[i], gr[i], 1e-3, 1e-4)) << ada << c << i;
      }
      // Double backward: d/dmu (or d/dx) of ||gx||^2.
      auto second = [&](const torch::Tensor& gx) {
        return torch::autograd::grad({gx.pow(2).sum()}, {ada ? mu : x})[0];
      };
      EXPECT_TRUE(torch::allclose(second(gy[0]), second(gr[0]), 1e-3, 1e-4))
          << ada << c;
    }
  }
  torch::InferenceMode guard;
  torch::Tensor x = torch::randn({2, 50, 16});
  EXPECT_TRUE(torch::allclose(NormElu(x), torch::elu(InstanceNormVertices(x)),
                              1e-4, 1e-5));
}

}  // namespace
}  // namespace facetune
