#!/usr/bin/env python3
"""Times the PyTorch peer (../shared/peer/ftgan_ref.py) as ftgan_ref.py's own
main() does, but per step and in both wall-clock and process CPU time, with
medians, so that it can be compared with bench/train_bench and bench/nn_bench
on a shared, loaded machine (CPU time is the figure that load disturbs least).

    MALLOC_MMAP_THRESHOLD_=4294967296 MALLOC_TRIM_THRESHOLD_=68719476736 \\
      OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 bench/peer_timing.py \\
      --peer ../shared/peer --vertices 6706 --batch 8 --threads 1 --steps 5

Prints one line per figure: name, median wall ms, median CPU ms, samples.
CPU time is the process's (all threads), so with --threads 2 it can exceed
the wall time.
"""
import argparse
import statistics
import sys
import time


def timed(fn, n):
    wall, cpu = [], []
    for _ in range(n):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append((time.perf_counter() - w0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    return statistics.median(wall), statistics.median(cpu), n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--peer', default='../shared/peer')
    ap.add_argument('--vertices', type=int, default=6706)
    ap.add_argument('--batch', type=int, default=8)
    ap.add_argument('--threads', type=int, default=1)
    ap.add_argument('--steps', type=int, default=5)
    ap.add_argument('--transfers', type=int, default=20)
    ap.add_argument('--classes', type=int, default=20)
    ap.add_argument('--channels', default='32,32,32,64')
    a = ap.parse_args()
    sys.path.insert(0, a.peer)
    import torch
    import ftgan_ref as ref
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    ch = tuple(int(c) for c in a.channels.split(','))
    h = ref.rand_hierarchy(a.vertices, len(ch))
    g = ref.Generator(h, ch)
    d = ref.Discriminator(h, a.classes, ch)
    nbr = h[1][0][:, :7]
    opt_g = torch.optim.Adam(g.parameters(), 1e-4, weight_decay=5e-5)
    opt_d = torch.optim.Adam(d.parameters(), 1e-4, weight_decay=5e-5)
    b = a.batch
    x = torch.randn(b, a.vertices, 3)
    s = torch.randn(b, a.vertices, 3)
    lx = torch.randint(0, a.classes, (b,))
    ls = torch.randint(0, a.classes, (b,))
    step = lambda: ref.train_step(g, d, opt_g, opt_d, x, lx, s, ls, nbr)
    step()  # warm-up, as ftgan_ref.py
    w, c, n = timed(step, a.steps)
    print(f'train_step_b{b} {w:.1f} {c:.1f} {n}  ({b * 1e3 / w:.2f} samples/s wall)')
    g.eval()
    with torch.inference_mode():
        for bb in (1, b):
            xi, si = x[:bb], s[:bb]
            for _ in range(3):
                g.decode(g.content(xi), g.style(si))
            w, c, n = timed(lambda: g.decode(g.content(xi), g.style(si)),
                            a.transfers if bb == 1 else max(5, a.transfers // 4))
            print(f'transfer_b{bb} {w:.2f} {c:.2f} {n}')


if __name__ == '__main__':
    main()
