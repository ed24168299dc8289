// What a training run is: the networks' options, the loss weights (paper
// Eqs. 5-10 and our extensions) and the optimizer's schedule.
#ifndef FACETUNE_TRAINER_TRAIN_OPTIONS_H_
#define FACETUNE_TRAINER_TRAIN_OPTIONS_H_

#include <cstdint>
#include <string>

#include "core/nn/facetune_gan.h"

namespace facetune::trainer {

struct LossWeights {
  double rec = 1.0;        // reconstruction, AVD in mm (Eq. 5)
  double cyc = 1.0;        // cycle, AVD in mm (Eq. 6)
  double srec = 0.4;       // style reconstruction, L1 on codes (Eq. 7)
  double adv = 1.0;        // adversarial, target class output only (Eq. 8)
  double feat = 1.0;       // feature matching, L1 on D features (Eq. 9)
  double r1 = 10.0;        // R1 gradient penalty on real samples (Eq. 10)
  double laplacian = 1.0;  // uniform Laplacian of translated meshes, mm
  // What the Laplacian term smooths. false (the paper): the translated mesh
  // itself, which also pulls every translation towards a smoother face than
  // the truth. true: the translation's displacement from the content face
  // (G(c, s) - G(c, s_x) with residual translation, else G(c, s) - x), so
  // that only the change of expression is asked to be smooth.
  bool laplacian_of_change = false;
  // Our extension, 0 = the paper's unpaired objective: AVD in mm between the
  // translation G(x, s) and the content subject's own mesh of the style
  // sample's class, when the training set has it (FaceScape and ict-coupled
  // hold every subject in every expression; CoMA does not).
  double pair = 0.0;
  // Exponent p of the paired loss's class balance: the term of a sample whose
  // target class is k is weighted by (m_k / m)^-p, normalized to mean 1 over
  // the classes, where m_k is class k's mean AVD from the subject's neutral
  // over the training subjects (mm) and m the mean of m_k (the neutral class
  // counts as m). 0 = every sample alike; 1 = every class's error counted
  // relative to its size, so small expressions (eye closing) are not
  // drowned by large ones.
  double pair_class_balance = 0.0;
};

struct TrainOptions {
  GeneratorOptions generator;
  DiscriminatorOptions discriminator;  // num_classes set from the data
  LossWeights weights;
  int64_t batch = 8;
  int64_t steps = 1000;  // generator updates (one D update each)
  double lr = 1e-4;      // Adam
  // Cosine decay of the learning rate from lr to lr * lr_final_fraction over
  // the run; 1 keeps it constant (the paper).
  double lr_final_fraction = 1.0;
  // Linear warm-up of the learning rate over the first steps; 0: none.
  int64_t lr_warmup_steps = 0;
  double weight_decay = 5e-5;
  double beta1 = 0.5;  // GAN-customary; the paper does not say
  double beta2 = 0.999;
  uint64_t seed = 0;
  int64_t log_every = 10;        // steps between CSV rows / progress lines
  int64_t eval_every = 0;        // steps between held-out E_transfer; 0: end
  int64_t checkpoint_every = 0;  // steps between checkpoints; 0: end only
  std::string checkpoint_path;   // empty: none
  std::string csv_path;          // empty: none
  int eval_triplets = 5;         // per expression for periodic evaluation
  // The linear path's expression basis (GeneratorOptions::linear_path).
  // false: PCA of the offsets from each subject's neutral (global modes).
  // true: first the classes' mean offsets, each local to its expression,
  // then PCA of what they leave; needs each subject's neutral (else PCA).
  bool class_expression_basis = false;
};

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_TRAIN_OPTIONS_H_
