#!/usr/bin/env python3
"""How well can a linear code of k dimensions hold an ict-coupled identity?

PCA of the neutral faces of the first 90% of subject folders, applied to the
last 10% (not facetune-train's seeded split, but subjects are i.i.d. draws,
so any 10% serves). Prints the mean
vertex distance (AVD, mm) of the held-out neutrals after projection on the
first k principal modes: the floor for any content code of k dimensions
that is linear in the mesh. docs/training.md quotes the table.

    /usr/bin/python3 scripts/identity_pca.py [DATASET_DIR]
"""
import glob
import sys

import numpy as np


def load_obj_vertices(path):
    v = []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                v.append([float(t) for t in line.split()[1:4]])
    return np.array(v, np.float32)


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else "/work/data-ict-coupled"
    subjects = sorted(glob.glob(root + "/subject_*"))
    if not subjects:
        sys.exit(f"no subject_* folders under {root}")
    x = np.stack([load_obj_vertices(sorted(glob.glob(s + "/models_reg/*neutral*"))[0])
                  for s in subjects])
    n, v, _ = x.shape
    n_train = int(round(n * 0.9))
    train = x[:n_train].reshape(n_train, -1)
    test = x[n_train:].reshape(n - n_train, -1)
    mu = train.mean(0)

    def avd(a, b):
        return np.linalg.norm((a - b).reshape(len(a), v, 3), axis=2).mean()

    print(f"{n} subjects, {v} vertices; held-out neutrals: {n - n_train}")
    print(f"mean face: AVD {avd(test, mu[None]):.3f} mm")
    _, _, vt = np.linalg.svd(train - mu, full_matrices=False)
    for k in [4, 8, 16, 20, 25, 32, 50, 100]:
        p = vt[:k]
        r = (test - mu) @ p.T @ p + mu
        print(f"k = {k:3d}: AVD {avd(test, r):.3f} mm")


if __name__ == "__main__":
    main()
