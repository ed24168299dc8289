// Registration of a user's face or head mesh of any topology to the ICT
// template (issue: "Bring your own head"): the template's 6,706 vertices
// placed on the user's surface, the similarity between the two frames, and
// how well it fits.
//
// The pipeline, all in the template's frame (mm):
//   1. a similarity: from landmarks when given (the user-frame positions of
//      ICT's 68 landmarks, core/data's IctModel::landmarks), else found
//      automatically: the principal axes and RMS size of both meshes (the
//      user's largest connected component, without separate parts) give
//      the 24 proper rotations between the axes (orderings and signs), each
//      refined by three rounds of scaled ICP against the ICT neutral (a
//      stride sample of `alignment_vertices` of its vertices); the three
//      that fit best are refined fully and the best wins;
//   2. the ICT identity modes as a shape prior: alternately the closest
//      user point of each template vertex (kept by the NICP rejection rules)
//      and a ridge least-squares fit of `identity_modes` coefficients and
//      the similarity;
//   2b. once the prior passes as a face, the identity modes again with
//      smooth detail along the normals beside them (a basis of Gaussian
//      functions, core/topology/normal_detail_basis.h) and less ridge, so
//      that detail beyond the identity model does not turn into identity
//      coefficients that slide the face along its surface;
//   3. non-rigid ICP from that fit (core/topology/nonrigid_icp.h), coarse
//      to fine, for what neither spans.
// The residual is the distance of each kept template vertex to the user's
// surface (its mean and 95th percentile); a mesh the identity fit stays
// farther than `max_prior_residual_mm` from (not a face), or a fit whose
// kept vertices are under `min_inlier_fraction` of the template or whose
// mean residual is above `max_mean_residual_mm`, is FailedPrecondition with
// the figures: never a silently wrong face.
#ifndef FACETUNE_CORE_DATA_FACE_REGISTRATION_H_
#define FACETUNE_CORE_DATA_FACE_REGISTRATION_H_

#include <Eigen/Core>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/ict_synth.h"
#include "core/mesh/mesh.h"
#include "core/topology/nonrigid_icp.h"
#include "core/topology/similarity.h"

namespace facetune {

struct RegistrationOptions {
  // User-frame positions of ICT's 68 landmarks ([68, 3]; a row of NaN: not
  // given); empty: automatic alignment.
  Eigen::MatrixX3d landmarks;
  int identity_modes = 100;  // of the ICT model's, <= its count
  // Ridge weight on the coefficients (in sds): less fits faces in the
  // identity span closer, more keeps out-of-span detail from turning into
  // pose and keeps the prior from fitting what is not a face. 30: on
  // eval-register's validation heads 3 is 5% better, but a sphere then
  // passes as a face (docs/registration.md "Choices").
  double identity_ridge = 30.0;
  int rigid_iterations = 15;  // scaled ICP rounds per initial rotation
  // Template vertices the similarity alignment matches (a stride sample of
  // the neutral; the prior and NICP use them all).
  int alignment_vertices = 1500;
  int identity_iterations = 10;  // closest points + identity fit rounds
  // Smooth detail along the normals (core/topology/normal_detail_basis.h),
  // fitted beside the identity modes after the prior has passed as a face,
  // for `detail_iterations` more rounds: the basis's functions (0: none)
  // and their sd (mm), the ridge on their coefficients (mm of normal
  // displacement) and on the identity's in that fit. With the detail taken
  // by its own functions, the identity needs far less ridge than above.
  // Chosen on eval-register's validation heads (docs/registration.md
  // "Choices").
  int detail_functions = 64;
  double detail_sd_mm = 15.0;
  double detail_ridge = 3.0;
  double detail_identity_ridge = 1.0;
  int detail_iterations = 5;
  NicpOptions nicp;  // distances in mm
  double min_inlier_fraction = 0.5;
  double max_mean_residual_mm = 1.0;
  // The identity fit's mean residual, at most: a surface the shape prior
  // cannot approach is not a face (NICP alone would cover a sphere).
  // (Measured: 0.34 mm for the test's faces, 1.3 mm for a head-sized
  // sphere.)
  double max_prior_residual_mm = 1.0;
};

struct Registration {
  Positions face;      // [6706, 3] mm, template order and frame
  Similarity to_user;  // template frame -> user frame
  double inlier_fraction = 0;
  double prior_residual_mm = 0;  // after the identity fit, before NICP
  double residual_mean_mm = 0;   // over kept template vertices
  double residual_p95_mm = 0;
  // Each user vertex's closest point on the registered face (triangle of
  // the template, barycentric weights) and its distance, in mm.
  std::vector<SurfacePoint> user_to_template;
  double seconds_alignment = 0, seconds_identity = 0, seconds_nicp = 0;
};

// InvalidArgument for a user mesh without triangles or with non-finite
// positions, or landmarks that are not [68, 3]; FailedPrecondition when the
// fit is rejected (above).
absl::StatusOr<Registration> RegisterFace(const IctModel& ict, const Mesh& user,
                                          const RegistrationOptions& options);

}  // namespace facetune

#endif  // FACETUNE_CORE_DATA_FACE_REGISTRATION_H_
