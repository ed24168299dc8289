#!/usr/bin/python3
"""Peak RSS (VmHWM) of facetune-server under large calls: the figures of
server/README.md, "Memory".

  batch: one fresh server per N, one Transfer of N copies of the template
         (N = 1, 8, 32, 64, 128), the server's RSS and peak after each;
  burst: one server, CONC (default 32) concurrent Transfers of one 64 MiB
         random-bytes mesh over 8 connections; the codes and the peak.

    B=build/release
    $B/tests/client/write_test_bundle /tmp/mem-repo ict 1
    mkdir -p /tmp/gen && /usr/bin/python3 -m grpc_tools.protoc --proto_path=proto \
      --python_out=/tmp/gen --grpc_python_out=/tmp/gen facetune/v1/facetune.proto
    /usr/bin/python3 scripts/memory-probe.py --gen-dir /tmp/gen \
      --server $B/server/facetune-server --repo /tmp/mem-repo batch
    CONC=64 /usr/bin/python3 scripts/memory-probe.py ... burst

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


def main():
    global ARGS
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--gen-dir", required=True)
    ap.add_argument("--server", required=True)
    ap.add_argument("--repo", required=True)
    ap.add_argument("mode", choices=["batch", "burst"])
    ARGS, extra = ap.parse_known_args()
    sys.path.insert(0, ARGS.gen_dir)
    import grpc
    from facetune.v1 import facetune_pb2 as pb
    from facetune.v1 import facetune_pb2_grpc as rpc
    (batch if ARGS.mode == "batch" else burst)(grpc, pb, rpc, extra)


if __name__ == "__main__":
    main()
