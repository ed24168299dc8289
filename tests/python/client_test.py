#!/usr/bin/python3
"""A facetune.v1 client in Python against the real facetune-server binary.

Uses Debian's python3-grpcio with code that grpc_tools.protoc generated from
proto/ into the build directory (tests/python/CMakeLists.txt). Starts the
server on a free loopback port over a repository holding the test bundle,
then checks ListModels, GetModel (the template, with its FTD1 trailer and
CRC) and Transfer: the result has the template's vertex count and finite,
face-sized coordinates, and a different expression gives a different face.

Python has no Draco codec here, so Transfer's input is GetModel's template
(a full Draco mesh with the template's triangles, which inputs accept) and
the output is requested with position_bits = 0: raw float32 positions in
Draco's sequential point-cloud coder, whose last 12 * N bytes before the
trailer are the N points' x, y, z in vertex order (docs/wire-format.md).

    client_test.py --gen-dir DIR --server FACETUNE_SERVER --write-bundle BIN
"""
import argparse
import math
import os
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time
import unittest
import zlib

ARGS = None


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def split_trailer(data):
    """(bitstream, flags) of facetune Draco bytes; checks the FTD1 trailer."""
    if len(data) < 16 + 11:
        raise ValueError("too short for Draco + trailer: %d bytes" % len(data))
    magic, flags, size, crc = struct.unpack("<4sIII", data[-16:])
    if magic != b"FTD1":
        raise ValueError("no FTD1 trailer")
    if size != len(data) - 16:
        raise ValueError("trailer size %d, bitstream %d" % (size, len(data) - 16))
    if zlib.crc32(data[:-4]) & 0xFFFFFFFF != crc:
        raise ValueError("trailer CRC mismatch")
    bitstream = data[:-16]
    if bitstream[:5] != b"DRACO":
        raise ValueError("no DRACO header")
    return bitstream, flags


def raw_positions(data):
    """Vertex positions of a positions-only, unquantized facetune mesh."""
    bitstream, flags = split_trailer(data)
    if not flags & 2:
        raise ValueError("not a positions-only mesh (flags %#x)" % flags)
    major, minor, encoder_type, method, header_flags = struct.unpack(
        "<BBBBH", bitstream[5:11])
    if (encoder_type, method) != (0, 0):
        raise ValueError("not a sequential point cloud: type %d method %d" %
                         (encoder_type, method))
    if header_flags & 0x8000:
        raise ValueError("metadata present; not expected")
    (num_points,) = struct.unpack("<I", bitstream[11:15])
    raw = 12 * num_points
    if len(bitstream) < 15 + raw:
        raise ValueError("%d points do not fit in %d bytes" %
                         (num_points, len(bitstream)))
    values = struct.unpack("<%df" % (3 * num_points), bitstream[-raw:])
    return [values[3 * i:3 * i + 3] for i in range(num_points)]


class PythonClientTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        sys.path.insert(0, ARGS.gen_dir)
        global grpc, pb, pb_grpc
        import grpc  # noqa: F401  (Debian's python3-grpcio)
        from facetune.v1 import facetune_pb2 as pb
        from facetune.v1 import facetune_pb2_grpc as pb_grpc

        cls.tmp = tempfile.mkdtemp(prefix="facetune-python-test-")
        repo = os.path.join(cls.tmp, "models")
        subprocess.run([ARGS.write_bundle, repo, "ict", "2"], check=True,
                       stdout=subprocess.DEVNULL)
        cls.port = free_port()
        cls.log = open(os.path.join(cls.tmp, "server.log"), "wb")
        cls.server = subprocess.Popen(
            [ARGS.server, "--model-repository", repo, "--host", "127.0.0.1",
             "--port", str(cls.port), "--health-port", "0",
             "--metrics-port", "0", "--threads", "1", "--reload-seconds", "0"],
            stdout=cls.log, stderr=subprocess.STDOUT)
        cls.channel = grpc.insecure_channel(
            "127.0.0.1:%d" % cls.port,
            options=[("grpc.max_receive_message_length", 65 << 20)])
        cls.stub = pb_grpc.FaceTuneStub(cls.channel)
        # Ready once ListModels answers with the model loaded.
        deadline = time.monotonic() + 60
        while True:
            try:
                r = cls.stub.ListModels(pb.ListModelsRequest(), timeout=5)
                if r.models:
                    break
            except grpc.RpcError as e:
                if e.code() != grpc.StatusCode.UNAVAILABLE:
                    raise
            if time.monotonic() > deadline or cls.server.poll() is not None:
                cls.tearDownClass()
                raise RuntimeError("the server did not become ready")
            time.sleep(0.2)

    @classmethod
    def tearDownClass(cls):
        cls.channel.close()
        cls.server.terminate()
        try:
            rc = cls.server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            cls.server.kill()
            rc = cls.server.wait()
        cls.log.close()
        if rc != 0:
            with open(os.path.join(cls.tmp, "server.log"), "rb") as f:
                sys.stderr.write(f.read().decode(errors="replace")[-4000:])
        shutil.rmtree(cls.tmp, ignore_errors=True)
        assert rc == 0, "facetune-server exited %d after SIGTERM" % rc

    def model(self):
        return pb.ModelRef(name="ict")

    def test_list_models(self):
        r = self.stub.ListModels(pb.ListModelsRequest(), timeout=30)
        self.assertEqual(len(r.models), 1)
        self.assertEqual(r.models[0].model.name, "ict")
        self.assertEqual(r.models[0].model.version, 2)

    def test_get_model(self):
        r = self.stub.GetModel(pb.GetModelRequest(model=self.model()),
                               timeout=30)
        self.assertEqual(r.info.model.version, 2)
        self.assertEqual(r.info.vertex_count, 6706)
        self.assertEqual(r.info.face_count, 13120)
        self.assertEqual(list(r.info.expressions),
                         ["neutral", "smile", "jaw_open"])
        self.assertGreater(r.info.style_size, 0)
        _, flags = split_trailer(r.template_mesh.draco)
        self.assertTrue(flags & 1, "template lacks the vertex-index attribute")

        omitted = self.stub.GetModel(
            pb.GetModelRequest(model=self.model(), omit_template=True),
            timeout=30)
        self.assertEqual(omitted.template_mesh.draco, b"")

    def transfer(self, **style):
        info = self.stub.GetModel(pb.GetModelRequest(model=self.model()),
                                  timeout=30)
        request = pb.TransferRequest(
            model=self.model(),
            contents=[info.template_mesh],
            style=pb.Style(**style),
            output=pb.OutputOptions(position_bits=0),
            return_codes=True)
        response = self.stub.Transfer(request, timeout=60)
        self.assertEqual(response.model.version, 2)
        self.assertEqual(len(response.meshes), 1)
        self.assertEqual(len(response.codes), 1)
        self.assertEqual(len(response.codes[0].style), info.info.style_size)
        return info, raw_positions(response.meshes[0].draco)

    def test_transfer(self):
        info, points = self.transfer(expression="smile")
        self.assertEqual(len(points), info.info.vertex_count)
        for p in points:
            for v in p:
                self.assertTrue(math.isfinite(v), p)
        # A face-sized object in millimetres (the ICT head is ~200 mm).
        extent = [max(p[k] for p in points) - min(p[k] for p in points)
                  for k in range(3)]
        self.assertTrue(all(10 < e < 2000 for e in extent), extent)
        # Another expression gives another face.
        _, jaw = self.transfer(expression="jaw_open")
        diff = max(abs(a - b) for p, q in zip(points, jaw) for a, b in zip(p, q))
        self.assertGreater(diff, 1e-3)

    def test_errors_are_grpc_codes(self):
        with self.assertRaises(grpc.RpcError) as e:
            self.stub.Transfer(pb.TransferRequest(
                model=self.model(), contents=[pb.Mesh(draco=b"garbage")],
                style=pb.Style(expression="smile")), timeout=30)
        self.assertEqual(e.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("contents[0]", e.exception.details())
        with self.assertRaises(grpc.RpcError) as e:
            self.stub.GetModel(pb.GetModelRequest(
                model=pb.ModelRef(name="nope")), timeout=30)
        self.assertEqual(e.exception.code(), grpc.StatusCode.NOT_FOUND)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--gen-dir", required=True)
    parser.add_argument("--server", required=True)
    parser.add_argument("--write-bundle", required=True)
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
