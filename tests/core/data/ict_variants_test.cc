// The ict-coupled benchmark's variants (docs/dataset.md "Variants"): the
// clean default unchanged to the byte, scan noise with the requested
// statistics, the second coupling law, the identity scale.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/data/ict_synth.h"
#include "core/data/scan_noise.h"
#include "core/eval/metrics.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

const IctModel& Model() {
  static const IctModel* model = [] {
    auto m = LoadIctModel(testing::IctDataDir());
    if (!m.ok()) std::abort();
    return new IctModel(*std::move(m));
  }();
  return *model;
}

IctSynth MakeSynth(const SynthOptions& options) {
  auto s = IctSynth::Create(Model(), options);
  if (!s.ok()) std::abort();
  return *std::move(s);
}

SynthOptions Options(CouplingLaw law = CouplingLaw::kIctCoupled) {
  SynthOptions o;
  o.subjects = 4;
  o.law = law;
  return o;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

uint64_t Fnv1a(const std::string& bytes, uint64_t h = 0xcbf29ce484222325ull) {
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

// FNV-1a 64 over the OBJ files of `dir`, subject by subject, expression by
// expression, in kFaceScapeExpressions order.
uint64_t MeshesChecksum(const std::string& dir, int subjects) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (int s = 0; s < subjects; ++s) {
    for (size_t e = 0; e < kFaceScapeExpressions.size(); ++e) {
      const std::string path =
          absl::StrCat(dir, "/subject_00", s, "/models_reg/", e + 1, "_",
                       std::string(kFaceScapeExpressions[e]), ".obj");
      const std::string bytes = ReadAll(path);
      EXPECT_FALSE(bytes.empty()) << path;
      h = Fnv1a(bytes, h);
    }
  }
  return h;
}

TEST(IctVariantsTest, CleanDefaultIsByteIdenticalToTheMainBenchmark) {
  // The values of `facetune-train synth --subjects 4` (seed 1, sigma 1,
  // ict-coupled, no noise) from the binary before the variants existed
  // (commit c00d449): 80 OBJ files of 36,462,022 bytes in all.
  const std::string out = testing::TempDir() + "/clean-default";
  std::filesystem::remove_all(out);
  ASSERT_TRUE(GenerateIctCoupled(MakeSynth(Options()), out).ok());
  EXPECT_EQ(MeshesChecksum(out, 4), 0x234aa15d6c374eceull);
  EXPECT_EQ(Fnv1a(ReadAll(out + "/metadata.json")), 0xd6d07691231d93cbull);
}

// Correlation of the field's coordinates between vertex pairs whose distance
// lies in [lo, hi] mm, pooled over `seeds` draws.
double FieldCorrelation(const Positions& at, double lo, double hi, int seeds) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(at.rows()) - 1);
  std::vector<std::pair<int, int>> pairs;
  while (pairs.size() < 400) {
    const int a = pick(rng), b = pick(rng);
    const double d = (at.row(a) - at.row(b)).norm();
    if (d >= lo && d <= hi) pairs.emplace_back(a, b);
  }
  double sab = 0, saa = 0, sbb = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    const ScanNoise n = DrawScanNoise(at, ScanNoiseOptions{}, 100 + seed);
    for (const auto& [a, b] : pairs) {
      for (int c = 0; c < 3; ++c) {
        sab += n.field(a, c) * n.field(b, c);
        saa += n.field(a, c) * n.field(a, c);
        sbb += n.field(b, c) * n.field(b, c);
      }
    }
  }
  return sab / std::sqrt(saa * sbb);
}

TEST(IctVariantsTest, ScanNoiseHasTheRequestedStatistics) {
  const Positions& at = Model().neutral.positions;
  // Independent part: sd 0.1 mm per coordinate, no correlation between
  // neighbouring vertices.
  const ScanNoise n = DrawScanNoise(at, ScanNoiseOptions{}, 42);
  const double white_sd = std::sqrt(n.white.squaredNorm() / n.white.size());
  EXPECT_NEAR(white_sd, 0.1, 0.003);
  double cross = 0;
  for (int64_t v = 0; v + 1 < at.rows(); ++v) {
    cross += n.white.row(v).dot(n.white.row(v + 1));
  }
  EXPECT_LT(std::abs(cross / n.white.squaredNorm()), 0.03);
  // Smooth part: sd 0.2 mm per coordinate over draws.
  double field_sq = 0;
  const int seeds = 20;
  for (int seed = 0; seed < seeds; ++seed) {
    field_sq += DrawScanNoise(at, ScanNoiseOptions{}, seed).field.squaredNorm();
  }
  EXPECT_NEAR(std::sqrt(field_sq / (seeds * 3.0 * at.rows())), 0.2, 0.03);
  // ~30 mm waves: sin(kr)/(kr) is 0.94 at 3 mm, 0 at 15 mm and most
  // negative (-0.22) at 21.4 mm.
  EXPECT_GT(FieldCorrelation(at, 2.5, 3.5, seeds), 0.85);
  EXPECT_LT(std::abs(FieldCorrelation(at, 14.5, 15.5, seeds)), 0.15);
  EXPECT_LT(FieldCorrelation(at, 20.5, 22.5, seeds), -0.1);
  // Deterministic in the seed.
  EXPECT_EQ(DrawScanNoise(at, ScanNoiseOptions{}, 42).field, n.field);
  EXPECT_NE(DrawScanNoise(at, ScanNoiseOptions{}, 43).white, n.white);
}

TEST(IctVariantsTest, NoisySetNoisesEveryMeshOnItsOwn) {
  SynthOptions o = Options();
  o.subjects = 2;
  o.noise_mm = 0.1;
  const IctSynth synth = MakeSynth(o);
  const std::string out = testing::TempDir() + "/noisy";
  std::filesystem::remove_all(out);
  auto ds = GenerateIctCoupled(synth, out);
  ASSERT_TRUE(ds.ok()) << ds.status();
  auto back = LoadFaceScape(out);
  ASSERT_TRUE(back.ok()) << back.status();
  std::vector<Eigen::MatrixXd> noise;
  for (const FaceSample& s : ds->samples) {
    const SubjectParams p = synth.DrawSubject(s.subject);
    noise.push_back(s.positions.cast<double>() -
                    synth.Expression(p, p, s.expression).cast<double>());
    // What is written is what is returned: the ground truth is noisy too.
    EXPECT_EQ(back->samples[&s - ds->samples.data()].positions, s.positions);
  }
  for (size_t i = 0; i < noise.size(); ++i) {
    const double sd = std::sqrt(noise[i].squaredNorm() / noise[i].size());
    // sqrt(0.1^2 + 0.2^2) = 0.224, the field's share varying by draw.
    EXPECT_GT(sd, 0.12) << i;
    EXPECT_LT(sd, 0.35) << i;
    if (i > 0) {
      EXPECT_NE(noise[i], noise[i - 1]) << i;
    }
  }
  std::ifstream meta_in(out + "/metadata.json");
  const nlohmann::json meta = nlohmann::json::parse(meta_in);
  EXPECT_EQ(meta["scan_noise"]["sigma_mm"], 0.1);
  EXPECT_EQ(meta["scan_noise"]["field_mm"], 0.2);
  EXPECT_FALSE(meta.contains("law"));
  // Regenerated from the same options: the same noisy meshes.
  auto again = GenerateIctCoupled(MakeSynth(o), out + "-again");
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->samples[7].positions, ds->samples[7].positions);
}

TEST(IctVariantsTest, SecondLawDiffersFromTheFirstAndIsDeterministic) {
  const IctSynth a = MakeSynth(Options());
  const IctSynth b = MakeSynth(Options(CouplingLaw::kIctCoupledB));
  const IctSynth b2 = MakeSynth(Options(CouplingLaw::kIctCoupledB));
  const SubjectParams p = b.DrawSubject(1), q = b.DrawSubject(2);
  // Same identities and neutral faces; different expressions.
  EXPECT_EQ(a.Expression(p, p, 0), b.Expression(p, p, 0));
  for (int e = 1; e < 20; ++e) {
    const std::string name = b.recipes()[e].name;
    EXPECT_GT(Avd(a.Expression(p, p, e), b.Expression(p, p, e)), 0.05) << name;
    EXPECT_GT(Avd(b.Expression(p, p, e), b.Identity(p)), 0.05) << name;
    EXPECT_EQ(b.Expression(p, p, e), b2.Expression(p, p, e)) << name;
  }
  // Its offsets depend on morphology beyond the style.
  SubjectParams q_with_p_style = q;
  q_with_p_style.intensity = p.intensity;
  q_with_p_style.asymmetry = p.asymmetry;
  for (int e : {1, 2, 16, 17}) {
    const Positions dp = b.Expression(p, p, e) - b.Identity(p);
    const Positions dq = b.Expression(q, q_with_p_style, e) - b.Identity(q);
    EXPECT_GT(Avd(dp, dq), 0.1) << b.recipes()[e].name;
  }
  const std::string out = testing::TempDir() + "/law-b";
  std::filesystem::remove_all(out);
  ASSERT_TRUE(GenerateIctCoupled(b, out).ok());
  std::ifstream meta_in(out + "/metadata.json");
  const nlohmann::json meta = nlohmann::json::parse(meta_in);
  EXPECT_EQ(meta["law"], "ict-coupled-b");
  EXPECT_EQ(meta["law_b"]["stretch_exponent"], 5.0);
  EXPECT_FALSE(meta.contains("scan_noise"));
}

TEST(IctVariantsTest, LawNamesRoundTrip) {
  for (CouplingLaw law :
       {CouplingLaw::kIctCoupled, CouplingLaw::kIctCoupledB}) {
    auto parsed = ParseCouplingLaw(CouplingLawName(law));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, law);
  }
  EXPECT_EQ(CouplingLawName(CouplingLaw::kIctCoupledB), "ict-coupled-b");
  EXPECT_EQ(ParseCouplingLaw("ict-coupled-c").status().code(),
            absl::StatusCode::kInvalidArgument);
  SynthOptions o = Options();
  o.noise_mm = -0.1;
  EXPECT_EQ(IctSynth::Create(Model(), o).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(IctVariantsTest, SigmaScalesTheIdentitySpread) {
  SynthOptions wide_options = Options();
  wide_options.identity_sigma = 1.5;
  const IctSynth base = MakeSynth(Options());
  const IctSynth wide = MakeSynth(wide_options);
  const Positions& n = Model().neutral.positions;
  for (int i = 0; i < 4; ++i) {
    const SubjectParams p = base.DrawSubject(i), w = wide.DrawSubject(i);
    ASSERT_EQ(w.identity.size(), 100u);
    for (size_t k = 0; k < w.identity.size(); ++k) {
      EXPECT_DOUBLE_EQ(w.identity[k], 1.5 * p.identity[k]);
    }
    EXPECT_EQ(w.intensity, p.intensity);
    const double spread_p = (base.Identity(p) - n).norm();
    const double spread_w = (wide.Identity(w) - n).norm();
    EXPECT_NEAR(spread_w / spread_p, 1.5, 1e-4) << i;
  }
  // Another seed draws other identities.
  SynthOptions seed2 = wide_options;
  seed2.seed = 2;
  EXPECT_NE(MakeSynth(seed2).DrawSubject(0).identity,
            wide.DrawSubject(0).identity);
}

}  // namespace
}  // namespace facetune
