"""``treegen view FILE.glb``: a local web page that plays an exported tree in three.js.

The page is static files shipped in the package (``treegen_addon/viewer/``: index.html,
viewer.js); three.js is not: it comes from npm (package.json pins it) and is served from a
folder on this machine: ``--three DIR``, else ``$TREEGEN_THREE``, else the first
``node_modules/three`` of the TreeGen checkout this runs from (``npm ci``, which ``make
test`` and ``make view`` run) or of the current folder or a folder above it (where a user
of the installed command ran ``npm ci`` or ``npm install three``). Nothing is fetched
from the network: the server listens on 127.0.0.1 only and serves

* ``/`` and ``/viewer.js``: the page;
* ``/three/...``: the three.js folder (``build/`` and ``examples/jsm/``);
* ``/model/NAME``: the file (and its folder's other files, for a .gltf with a .bin);
* ``/config.json``: the file's name and whether the page runs its checks.

The page lists the file's animation clips and cross-fades to the one chosen.

With ``--check DIR`` the page runs its self-checks (the clip, every clip and a Calm to
Storm cross-fade, the skin, the shader wind, the levels of detail, the console) and posts them to ``/report``; the server writes
``DIR/report.json`` and one PNG per case, prints where and exits - the route by which the
test suite drives a real browser (tests/cli/test_viewer.py). No bpy here.
"""

from __future__ import annotations

import base64
import http.server
import json
import mimetypes
import re
import sys
import threading
import os
import urllib.parse
import webbrowser
from pathlib import Path

from ..formats import gltf_json
from .common import PROG, UsageError

PAGE_DIR = Path(__file__).resolve().parents[1] / "viewer"
CHECKOUT = Path(__file__).resolve().parents[2]    # a TreeGen checkout (or site-packages)
REPO_THREE = CHECKOUT / "node_modules" / "three"
THREE_ENV = "TREEGEN_THREE"
THREE_HINT = (f"pass --three DIR or set {THREE_ENV}=DIR, DIR the folder of the npm package "
              "three (in a TreeGen checkout `npm ci` installs it as node_modules/three, and "
              "`make test` and `make view` run that; elsewhere `npm install three` makes "
              "one)")
THREE_NEEDS = ("build/three.module.js", "build/three.core.js",
               "examples/jsm/loaders/GLTFLoader.js", "examples/jsm/controls/OrbitControls.js")
PAGE_FILES = {"/": "index.html", "/index.html": "index.html", "/viewer.js": "viewer.js"}
TYPES = {".js": "text/javascript", ".mjs": "text/javascript", ".html": "text/html",
         ".json": "application/json", ".glb": "model/gltf-binary",
         ".gltf": "model/gltf+json", ".bin": "application/octet-stream",
         ".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
MAX_REPORT_BYTES = 64 * 1024 * 1024
CASE_NAME = re.compile(r"^[A-Za-z0-9_-]{1,40}$")


def check_three(three: Path) -> list[str]:
    """Problems with a three.js folder (empty when it has what the page imports)."""
    if not three.is_dir():
        return [f"three.js not found: {three} is missing; {THREE_HINT}"]
    missing = [name for name in THREE_NEEDS if not (three / name).is_file()]
    if missing:
        return [f"{three} is not the npm package three: {', '.join(missing)} missing"]
    return []


def three_candidates(cwd: Path) -> list[Path]:
    """Where three.js is looked for without --three or $TREEGEN_THREE: the checkout's
    node_modules/three (when this runs from one), then that of the current folder and of
    every folder above it."""
    found = [REPO_THREE] if (CHECKOUT / "package.json").is_file() else []
    for folder in [cwd, *cwd.parents]:
        if folder / "node_modules" / "three" not in found:
            found.append(folder / "node_modules" / "three")
    return found


def find_three(option: str | None, environ=os.environ, cwd: Path | None = None):
    """(three.js folder, problems): --three, else $TREEGEN_THREE, else the first
    complete folder of three_candidates."""
    for given, where in ((option, "--three"), (environ.get(THREE_ENV), THREE_ENV)):
        if given:
            three = Path(given).expanduser()
            return three, [f"{where}: {p}" for p in check_three(three)]
    cwd = Path.cwd() if cwd is None else cwd
    candidates = three_candidates(cwd.resolve())
    for three in candidates:
        if not check_three(three):
            return three, []
    incomplete = [str(t) for t in candidates if t.is_dir()]
    looked = (f"{REPO_THREE} (this checkout's), " if candidates[0] == REPO_THREE else "") + \
        f"node_modules/three in {cwd} and the folders above it"
    return None, [f"three.js not found: looked for {looked}"
                  + (f" ({', '.join(incomplete)}: not the npm package three, some of "
                     f"{', '.join(THREE_NEEDS)} missing)" if incomplete else "")
                  + f"; {THREE_HINT}"]


def _inside(base: Path, rel: str) -> Path | None:
    """base/rel when it is a file under base (no way out with .. or links), else None."""
    try:
        path = (base / rel).resolve()
        path.relative_to(base.resolve())
    except (ValueError, OSError):
        return None
    return path if path.is_file() else None


class _Server(http.server.ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, port, *, model: Path, three: Path, check_dir: Path | None, verbose):
        self.model, self.three, self.check_dir, self.verbose = model, three, check_dir, verbose
        self.report: dict | None = None
        self.reported = threading.Event()
        super().__init__(("127.0.0.1", port), _Handler)


class _Handler(http.server.BaseHTTPRequestHandler):
    server: _Server

    def log_message(self, fmt, *args):  # quiet unless --verbose
        if self.server.verbose:
            sys.stderr.write(f"{PROG} view: {self.address_string()} {fmt % args}\n")

    def _send(self, status: int, body: bytes, ctype: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _file(self, path: Path | None) -> None:
        if path is None:
            self._send(404, b"not found\n", "text/plain")
            return
        ctype = TYPES.get(path.suffix.lower()) or mimetypes.guess_type(path.name)[0]
        self._send(200, path.read_bytes(), ctype or "application/octet-stream")

    def do_GET(self):
        srv = self.server
        route = urllib.parse.unquote(urllib.parse.urlsplit(self.path).path)
        if route in PAGE_FILES:
            self._file(PAGE_DIR / PAGE_FILES[route])
        elif route == "/config.json":
            config = {"model": "model/" + urllib.parse.quote(srv.model.name),
                      "name": srv.model.name, "check": srv.check_dir is not None}
            self._send(200, json.dumps(config).encode(), TYPES[".json"])
        elif route.startswith("/three/"):
            self._file(_inside(srv.three, route[len("/three/"):]))
        elif route.startswith("/model/"):
            self._file(_inside(srv.model.parent, route[len("/model/"):]))
        elif route == "/favicon.ico":
            self._send(204, b"", "image/x-icon")
        else:
            self._file(None)

    do_HEAD = do_GET

    def do_POST(self):
        srv = self.server
        if self.path != "/report" or srv.check_dir is None:
            self._send(404, b"not found\n", "text/plain")
            return
        size = int(self.headers.get("Content-Length") or 0)
        if not 0 < size <= MAX_REPORT_BYTES:
            self._send(413, b"bad size\n", "text/plain")
            return
        try:
            report = json.loads(self.rfile.read(size))
            shots = report.pop("screenshots", {}) or {}
            srv.check_dir.mkdir(parents=True, exist_ok=True)
            written = []
            for name, url in shots.items():
                if not CASE_NAME.match(name) or not url.startswith("data:image/png;base64,"):
                    raise ValueError(f"bad screenshot {name!r}")
                (srv.check_dir / f"{name}.png").write_bytes(
                    base64.b64decode(url.split(",", 1)[1]))
                written.append(f"{name}.png")
            report["screenshot_files"] = written
            (srv.check_dir / "report.json").write_text(json.dumps(report, indent=1) + "\n")
        except (ValueError, AttributeError, OSError) as err:
            self._send(400, f"bad report: {err}\n".encode(), "text/plain")
            return
        self._send(200, b"ok\n", "text/plain")
        srv.report = report
        srv.reported.set()


def clip_names(model: Path) -> list[str]:
    """The names of a glTF file's animations, in order ([] when it has none, or when it
    cannot be read: the page then says why it cannot load it)."""
    try:
        doc, _ = gltf_json.read(model, "glb" if model.suffix.lower() == ".glb" else "gltf")
    except (OSError, ValueError, KeyError, UnicodeDecodeError):
        return []
    return [str(a.get("name") or f"animation {i}")
            for i, a in enumerate(doc.get("animations") or [])]


def cmd_view(args) -> int:
    model = Path(args.file).expanduser()
    problems = []
    if not model.is_file():
        problems.append(f"no such file: {model}")
    elif model.suffix.lower() not in (".glb", ".gltf"):
        problems.append(f"{model}: not a glTF file (.glb or .gltf)")
    three, three_problems = find_three(args.three)
    problems += three_problems
    if not (0 <= args.port <= 65535):
        problems.append(f"--port {args.port}: not a port number (0 picks a free one)")
    if problems:
        raise UsageError(problems)
    check_dir = Path(args.check).expanduser().resolve() if args.check else None
    try:
        server = _Server(args.port, model=model.resolve(), three=three.resolve(),
                         check_dir=check_dir, verbose=args.verbose)
    except OSError as err:
        raise UsageError(f"cannot listen on 127.0.0.1:{args.port}: {err.strerror or err}")
    url = f"http://127.0.0.1:{server.server_address[1]}/"
    print(f"{PROG} view: {model} at {url} (Ctrl-C stops)", flush=True)
    clips = clip_names(model)
    print(f"{PROG} view: clips {', '.join(clips)}" if clips else f"{PROG} view: no clips",
          flush=True)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    if not args.no_browser:
        webbrowser.open(url)
    try:
        if check_dir is None:
            thread.join()
            return 0
        if not server.reported.wait(args.timeout):
            print(f"{PROG} view: error: no check report within {args.timeout:g} s",
                  file=sys.stderr)
            return 1
        failed = server.report.get("errors") or []
        print(f"{PROG} view: check report in {check_dir / 'report.json'} "
              f"({'failed: ' + '; '.join(map(str, failed)) if failed else 'ok'})", flush=True)
        return 1 if failed else 0
    except KeyboardInterrupt:
        print(f"\n{PROG} view: stopped", flush=True)
        return 0
    finally:
        server.shutdown()
        server.server_close()
