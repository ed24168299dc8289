#include "core/model/architecture.h"

namespace facetune {

GeneratorOptions GeneratorOptionsFrom(const BundleArchitecture& a) {
  GeneratorOptions o;
  o.channels = a.channels;
  o.content_dim = a.content_dim;
  o.style_dim = a.style_dim;
  o.hidden = a.hidden;
  o.mapping = a.mapping;
  o.linear_path = a.linear_path;
  o.identity_frames = a.identity_frames;
  o.identity_frames_level = a.identity_frames_level;
  o.residual = a.residual;
  return o;
}

BundleArchitecture ArchitectureFrom(const GeneratorOptions& g,
                                    const HierarchyOptions& hierarchy,
                                    const SpiralOptions& spirals) {
  BundleArchitecture a;
  a.channels = g.channels;
  a.content_dim = g.content_dim;
  a.style_dim = g.style_dim;
  a.hidden = g.hidden;
  a.mapping = g.mapping;
  a.linear_path = g.linear_path;
  a.identity_frames = g.identity_frames;
  a.identity_frames_level = static_cast<int32_t>(g.identity_frames_level);
  a.residual = g.residual;
  a.spiral_length = spirals.length;
  a.spiral_dilation = spirals.dilation;
  a.hierarchy_levels = hierarchy.levels;
  a.hierarchy_factor = hierarchy.factor;
  return a;
}

}  // namespace facetune
