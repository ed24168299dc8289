#!/usr/bin/env python3
"""Serves the rig viewer (client/viewer) for one .glb on loopback.

    python3 scripts/view-rig.py RIG.glb [--port 8000]

Open the printed address: a slider per morph target. Paths served: / and
/viewer.js (client/viewer), /rig.glb (the file), /three/... (three.js from
tests/js/node_modules, pinned in tests/js/package-lock.json and installed by
scripts/install-deps.sh). Port 0 picks a free one; the first line printed is
"serving http://127.0.0.1:PORT/".
"""
import argparse
import http.server
import mimetypes
import os
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
VIEWER = ROOT / "client" / "viewer"
THREE = ROOT / "tests" / "js" / "node_modules" / "three"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("glb", help="the rig (.glb)")
    parser.add_argument("--port", type=int, default=8000)
    args = parser.parse_args()
    glb = pathlib.Path(args.glb).resolve()
    if not glb.is_file():
        sys.exit(f"view-rig: no such file: {args.glb}")
    if not (THREE / "build" / "three.module.js").is_file():
        sys.exit(f"view-rig: three.js is not installed in {THREE} "
                 "(scripts/install-deps.sh installs it)")

    class Handler(http.server.BaseHTTPRequestHandler):
        def resolve(self):
            path = self.path.split("?", 1)[0]
            if path in ("/", "/index.html"):
                return VIEWER / "index.html"
            if path == "/viewer.js":
                return VIEWER / "viewer.js"
            if path == "/rig.glb":
                return glb
            if path.startswith("/three/"):
                p = (THREE / path[len("/three/"):]).resolve()
                if THREE in p.parents and p.is_file():
                    return p
            return None

        def do_GET(self):
            p = self.resolve()
            if p is None:
                self.send_error(404)
                return
            body = p.read_bytes()
            kind = "model/gltf-binary" if p.suffix == ".glb" else (
                mimetypes.guess_type(p.name)[0] or "application/octet-stream")
            if p.suffix == ".js":
                kind = "text/javascript"
            self.send_response(200)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", args.port), Handler)
    print(f"serving http://127.0.0.1:{server.server_address[1]}/", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
