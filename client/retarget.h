// `facetune retarget`: a performance onto an avatar through the Retarget
// stream (client/retarget_stream.h).
//
//   --frames DIR|GLOB    the performer's face per frame (template order),
//                        sorted by name: OUT/<frame stem>.<format> each;
//   --weights FILE.csv   a Live Link Face take (client/live_link_csv.h):
//                        OUT a directory: OUT/frame_<000000>.<format> per
//                        row; OUT ending in .glb: the avatar's rig
//                        (GenerateRig, ARKit names for a model of ICT's
//                        shapes) with the take as a morph-weight animation.
// Outputs are written atomically, each as its answer arrives. A progress
// line goes to `progress` (redrawn on a terminal), then a summary.
#ifndef FACETUNE_CLIENT_RETARGET_H_
#define FACETUNE_CLIENT_RETARGET_H_

#include <ostream>
#include <string>

#include "absl/status/status.h"
#include "client/commands.h"
#include "client/rpc_client.h"

namespace facetune::client {

struct RetargetCommand {
  ModelSelection model;
  OutputSelection output_options;
  std::string target;             // the avatar's face file
  std::string frames;             // DIR or GLOB; or
  std::string weights_csv;        // a Live Link Face CSV
  std::string performer_neutral;  // optional face file
  std::string out;                // directory, or .glb with weights_csv
  std::string format = "obj";     // of a sequence: obj ply off stl drc
  float fps = 60.0f;              // of the frames (smoothing, .glb times)
  bool smoothing = false;         // the 1-euro filter at its defaults
  bool latest_only = false;
  bool terminal = false;  // redraw the progress line in place
};

absl::Status RunRetarget(FaceTuneClient& client, const RetargetCommand& command,
                         std::ostream& progress);

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_RETARGET_H_
