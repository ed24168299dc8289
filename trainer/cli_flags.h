// facetune-train's flags shared by its subcommands and those of the eval
// subcommands (eval-stream, eval-rig, eval-register), split from main.cc
// for size; main.cc owns the rest. Each Add*() adds one subcommand to `app`
// bound to its options struct.
#ifndef FACETUNE_TRAINER_CLI_FLAGS_H_
#define FACETUNE_TRAINER_CLI_FLAGS_H_

#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "trainer/eval_register_command.h"
#include "trainer/eval_rig_command.h"
#include "trainer/eval_stream_command.h"
#include "trainer/split_options.h"
#include "trainer/tune_rig_command.h"

namespace facetune::trainer {

// $FACETUNE_DATA_DIR, else ../shared/data/ict-face.
std::string DefaultIctDir();

// --split test|val.
void AddSplitPart(CLI::App* cmd, SplitPart* part);

// `smoothing` receives --smoothing's (min_cutoff_hz, beta) pairs.
CLI::App* AddEvalStream(CLI::App& app, EvalStreamOptions* o,
                        std::vector<float>* smoothing);
CLI::App* AddEvalRig(CLI::App& app, EvalRigOptions* o);
CLI::App* AddEvalRegister(CLI::App& app, EvalRegisterOptions* o);
CLI::App* AddTuneRig(CLI::App& app, TuneRigCommandOptions* o);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_CLI_FLAGS_H_
