// ICT-FaceKit's 53 expression shapes under Apple ARKit's 52 blendshape
// names (ARFaceAnchor.BlendShapeLocation), the names face trackers (ARKit,
// Live Link Face) drive a rig with.
//
// The mapping: `_L` / `_R` become `Left` / `Right`, from the subject's point
// of view in both (ICT's eyeBlink_L closes the subject's left eye, at +x in
// its frame; so does ARKit's eyeBlinkLeft); browInnerUp and cheekPuff, one
// shape each in ARKit, are the sums of ICT's _L and _R shapes; tongueOut,
// which ICT lacks, is omitted. 51 shapes result.
#ifndef FACETUNE_CORE_DATA_ARKIT_NAMES_H_
#define FACETUNE_CORE_DATA_ARKIT_NAMES_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune {

// ARKit's 52 names in Apple's order (eyeBlinkLeft ... tongueOut).
const std::vector<std::string>& ArkitBlendshapeNames();

// ICT-FaceKit's 53 expression names (the files of the data's expression/).
const std::vector<std::string>& IctExpressionNames();

// The ARKit shape an ICT shape is (part of): "eyeBlink_L" -> "eyeBlinkLeft",
// "browInnerUp_R" -> "browInnerUp" (summed with its _L); "" for a name that
// is not one of IctExpressionNames().
std::string ArkitNameOfIct(const std::string& ict);

// ARKit's names ICT has no shape for: {"tongueOut"}.
const std::vector<std::string>& ArkitNamesWithoutIctShape();

// The ARKit rig of an ICT-named one: `shapes` must hold each of
// IctExpressionNames() once (any order; others are ignored), whole faces
// over `neutral` ([V, 3] mm). The result is in ArkitBlendshapeNames() order
// without tongueOut; a summed shape is neutral + both shapes' offsets.
// InvalidArgument naming the missing shapes, or for a vertex count that is
// not the neutral's.
absl::StatusOr<std::vector<RigShape>> IctRigToArkit(
    const Positions& neutral, const std::vector<RigShape>& shapes);

}  // namespace facetune

#endif  // FACETUNE_CORE_DATA_ARKIT_NAMES_H_
