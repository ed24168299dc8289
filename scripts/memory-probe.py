#!/usr/bin/python3
"""Peak RSS (VmHWM) of facetune-server under large calls: the figures of
server/README.md, "Memory".

  batch: one fresh server per N, one Transfer of N copies of the template
         (N = 1, 8, 32, 64, 128), the server's RSS and peak after each;
  burst: one server, CONC (default 32) concurrent Transfers of one 64 MiB
         random-bytes mesh over 8 connections; the codes and the peak;
  register: one fresh server per head, one Register of ICT's neutral in
         metres, subdivided 0, 1 and 2 times (6,706 to 106,177 vertices;
         needs --cli and --ict), the peak against Register's reservation.

    B=build/release
    $B/tests/client/write_test_bundle /tmp/mem-repo ict 1
    mkdir -p /tmp/gen && /usr/bin/python3 -m grpc_tools.protoc --proto_path=proto \
      --python_out=/tmp/gen --grpc_python_out=/tmp/gen facetune/v1/facetune.proto
    /usr/bin/python3 scripts/memory-probe.py --gen-dir /tmp/gen \
      --server $B/server/facetune-server --repo /tmp/mem-repo batch
    CONC=64 /usr/bin/python3 scripts/memory-probe.py ... burst
    /usr/bin/python3 scripts/memory-probe.py ... --cli $B/client/facetune \
      --ict ../shared/data/ict-face register

Extra arguments after the mode go to the server (e.g. --memory-budget-mib 512).
"""
import argparse
import concurrent.futures as cf
import os
import socket
import subprocess
import sys
import time

ARGS = None


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def status_mib(pid, key):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024
    return -1


def channel_options():
    return [("grpc.max_receive_message_length", 1 << 30),
            ("grpc.max_send_message_length", 1 << 30),
            ("grpc.use_local_subchannel_pool", 1)]


def start(grpc, pb, rpc, extra):
    port = free_port()
    p = subprocess.Popen(
        [ARGS.server, "--host", "127.0.0.1", "--port", str(port),
         "--health-port", "0", "--metrics-port", "0",
         "--model-repository", ARGS.repo, "--workers", "2", "--threads", "1",
         *extra], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    target = f"127.0.0.1:{port}"
    stub = rpc.FaceTuneStub(grpc.insecure_channel(target, channel_options()))
    for _ in range(300):
        try:
            stub.ListModels(pb.ListModelsRequest(), timeout=1)
            break
        except grpc.RpcError:
            time.sleep(0.1)
    return p, target, stub


def template(pb, stub):
    return stub.GetModel(
        pb.GetModelRequest(model=pb.ModelRef(name="ict"))).template_mesh.draco


def batch(grpc, pb, rpc, extra):
    for n in [1, 8, 32, 64, 128]:
        p, _, stub = start(grpc, pb, rpc, extra)
        idle = status_mib(p.pid, "VmRSS")
        req = pb.TransferRequest(
            model=pb.ModelRef(name="ict"),
            contents=[pb.Mesh(draco=template(pb, stub))] * n,
            style=pb.Style(expression="smile"))
        try:
            stub.Transfer(req, timeout=300)
            code = "OK"
        except grpc.RpcError as e:
            code = e.code().name
        print(f"N={n:4d} {code:17s} idle {idle:5.0f} MiB, peak "
              f"{status_mib(p.pid, 'VmHWM'):5.0f} MiB "
              f"(+{status_mib(p.pid, 'VmHWM') - idle:.0f})")
        p.terminate()
        p.wait()


def burst(grpc, pb, rpc, extra):
    conc = int(os.environ.get("CONC", "32"))
    p, target, stub = start(grpc, pb, rpc, extra)
    idle = status_mib(p.pid, "VmRSS")
    big = pb.TransferRequest(
        model=pb.ModelRef(name="ict"),
        contents=[pb.Mesh(draco=os.urandom(64 << 20))],
        style=pb.Style(expression="smile"))
    stubs = [rpc.FaceTuneStub(grpc.insecure_channel(target, channel_options()))
             for _ in range(8)]
    first = {}

    def one(i):
        try:
            stubs[i % 8].Transfer(big, timeout=300)
            return "OK"
        except grpc.RpcError as e:
            first.setdefault(e.code().name, e.details())
            return e.code().name

    with cf.ThreadPoolExecutor(conc) as ex:
        codes = list(ex.map(one, range(conc)))
    print(f"{conc} x 64 MiB: " +
          ", ".join(f"{c} {codes.count(c)}" for c in sorted(set(codes))) +
          f"; idle {idle:.0f} MiB, peak {status_mib(p.pid, 'VmHWM'):.0f} MiB")
    for c, m in first.items():
        print(f"  {c}: {m}")
    p.terminate()
    p.wait()


def subdivided_neutral(path, times):
    """ICT's neutral (mm) split `times` times at edge midpoints, in metres."""
    vs, fs = [], []
    for line in open(path):
        p = line.split()
        if p and p[0] == "v":
            vs.append([float(x) for x in p[1:4]])
        elif p and p[0] == "f":
            idx = [int(x.split("/")[0]) - 1 for x in p[1:]]
            fs += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
    for _ in range(times):
        mid = {}

        def m(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                mid[key] = len(vs)
                vs.append([(x + y) / 2 for x, y in zip(vs[a], vs[b])])
            return mid[key]
        nf = []
        for a, b, c in fs:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
        fs = nf
    return ([[0.001 * x for x in v] for v in vs], fs)


def register(grpc, pb, rpc, extra):
    import tempfile
    tmp = tempfile.mkdtemp()
    for times in [0, 1, 2]:
        vs, fs = subdivided_neutral(os.path.join(ARGS.ict, "neutral.obj"), times)
        obj, drc = f"{tmp}/head{times}.obj", f"{tmp}/head{times}.drc"
        with open(obj, "w") as out:
            out.writelines(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in vs)
            out.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in fs)
        subprocess.run([ARGS.cli, "convert", obj, drc, "--method", "sequential",
                        "--bits", "30"], check=True, stdout=subprocess.DEVNULL)
        p, _, stub = start(grpc, pb, rpc,
                           ["--registration-prior", ARGS.ict, *extra])
        idle = status_mib(p.pid, "VmRSS")
        req = pb.RegisterRequest(model=pb.ModelRef(name="ict"),
                                 head=pb.Mesh(draco=open(drc, "rb").read()))
        t = time.time()
        try:
            stub.Register(req, timeout=300)
            code = "OK"
        except grpc.RpcError as e:
            code = e.code().name
        peak = status_mib(p.pid, "VmHWM")
        reserved = 32 + len(vs) * 512 / (1 << 20)  # RegisterWorkingBytes
        print(f"{len(vs):7d} vertices {code:5s} {time.time() - t:5.2f} s: idle "
              f"{idle:5.0f} MiB, peak {peak:5.0f} MiB (+{peak - idle:.0f}; "
              f"Register reserves {reserved:.0f})")
        p.terminate()
        p.wait()


def main():
    global ARGS
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--gen-dir", required=True)
    ap.add_argument("--server", required=True)
    ap.add_argument("--repo", required=True)
    ap.add_argument("--cli", help="facetune (register mode)")
    ap.add_argument("--ict", help="ICT-FaceKit's data (register mode)")
    ap.add_argument("mode", choices=["batch", "burst", "register"])
    ARGS, extra = ap.parse_known_args()
    sys.path.insert(0, ARGS.gen_dir)
    import grpc
    from facetune.v1 import facetune_pb2 as pb
    from facetune.v1 import facetune_pb2_grpc as rpc
    {"batch": batch, "burst": burst, "register": register}[ARGS.mode](
        grpc, pb, rpc, extra)


if __name__ == "__main__":
    main()
