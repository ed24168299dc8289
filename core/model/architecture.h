// The one mapping between a bundle's architecture record (BundleArchitecture,
// what a bundle stores) and the generator's construction options
// (GeneratorOptions, what the network is built from). The trainer writes a
// bundle's architecture with ArchitectureFrom; FaceModel and the tests
// rebuild the network with GeneratorOptionsFrom.
#ifndef FACETUNE_CORE_MODEL_ARCHITECTURE_H_
#define FACETUNE_CORE_MODEL_ARCHITECTURE_H_

#include "core/model/bundle.h"
#include "core/nn/facetune_gan.h"
#include "core/topology/hierarchy.h"
#include "core/topology/spiral.h"

namespace facetune {

// The generator options of `architecture` (its network fields; the
// hierarchy and spiral fields describe the topology, not the network).
GeneratorOptions GeneratorOptionsFrom(const BundleArchitecture& architecture);

// The architecture record of a generator built with `generator` on a mesh
// hierarchy built with `hierarchy` and spirals computed with `spirals`.
BundleArchitecture ArchitectureFrom(const GeneratorOptions& generator,
                                    const HierarchyOptions& hierarchy,
                                    const SpiralOptions& spirals = {});

}  // namespace facetune

#endif  // FACETUNE_CORE_MODEL_ARCHITECTURE_H_
