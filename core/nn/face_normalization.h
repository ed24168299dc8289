// Positions in millimetres <-> the networks' normalized units, per vertex
// and axis: x_n = (x - mean) / std, with the training set's statistics
// (mean, std [1, V, 3] float32 mm; faces [B, V, 3] float32). One
// implementation for the trainer, FaceModel and the tests.
#ifndef FACETUNE_CORE_NN_FACE_NORMALIZATION_H_
#define FACETUNE_CORE_NN_FACE_NORMALIZATION_H_

#include <ATen/ATen.h>

namespace facetune {

inline at::Tensor NormalizeFaces(const at::Tensor& mm, const at::Tensor& mean,
                                 const at::Tensor& std) {
  return (mm - mean) / std;
}

inline at::Tensor DenormalizeFaces(const at::Tensor& normalized,
                                   const at::Tensor& mean,
                                   const at::Tensor& std) {
  return normalized * std + mean;
}

// Faces x (mm) moved by a change in normalized units (a difference of two
// decoder outputs, e.g. Generator::decode_change): x + change * std, in mm.
// The residual translation x + G(c, s) - G(c, s_x).
inline at::Tensor AddNormalizedChange(const at::Tensor& x_mm,
                                      const at::Tensor& change,
                                      const at::Tensor& std) {
  return x_mm + change * std;
}

}  // namespace facetune

#endif  // FACETUNE_CORE_NN_FACE_NORMALIZATION_H_
