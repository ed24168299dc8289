// The CSV that Epic's Live Link Face app records for a take: a header
//   Timecode,BlendShapeCount,EyeBlinkLeft,...,TongueOut,HeadYaw,HeadPitch,
//   HeadRoll,LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,
//   RightEyeRoll
// then one row per frame: a timecode HH:MM:SS:FF.mmm, the count (52), the
// 52 ARKit blendshape weights in [0, 1] (PascalCase names) and 9 head and
// eye rotations.
#ifndef FACETUNE_CLIENT_LIVE_LINK_CSV_H_
#define FACETUNE_CLIENT_LIVE_LINK_CSV_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace facetune::client {

struct WeightTake {
  // The blendshape columns' names as ARKit spells them (eyeBlinkLeft), in
  // file order; the rotation columns are not kept.
  std::vector<std::string> names;
  std::vector<std::string> timecodes;       // one per frame
  std::vector<std::vector<float>> weights;  // [frames][names]
};

// InvalidArgument naming the file and line for: no Timecode column, a
// blendshape column ARKit does not name, a row with another column count,
// a value that is not a finite number, no frames. Rows that are empty are
// skipped.
absl::StatusOr<WeightTake> ReadLiveLinkCsv(const std::string& path);

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_LIVE_LINK_CSV_H_
