"""algcl against its peers, POV-Ray 3.7 and surf 1.0.6: the same surfaces, size and view.

    apt-get install povray surf-alggeo-nox               # the peers (benchmark extras only)
    python benchmarks/peers.py                           # 1024x1024, median of 5, the five surfaces
    python benchmarks/peers.py --size 256 --runs 3 --surfaces steiner kummer --images /tmp/peers

Each surface is drawn by

* algcl: `Scene.render` with its defaults (solver auto, double precision on PoCL's CPU device),
  timed around the call on a warm program (built by a first, untimed render); and, for fairness,
  the command line ``algcl render NAME --size WxH -o out.png`` timed as a process (Python start,
  imports, the cached compile and PoCL build, the render and the PNG: algcl-cli, with
  ALGCL_NO_SERVER set), and the same command as a user runs it, served by the server that an
  earlier render started (`algcl.server.start_in_background`; algcl-served: the client's whole
  process; the benchmark's first two renders, untimed, start it, and it is stopped at the end);
* povray: POV-Ray's ``polynomial`` object with P's exact coefficients (printed from
  `CompiledSurface.exact_polynomial` as doubles), ``clipped_by`` and ``bounded_by`` algcl's clip
  sphere, algcl's camera written as POV's location, direction, right and up vectors (so the picture
  is neither mirrored by POV's left-handed coordinates nor resized by its horizontal ``angle``:
  the rays are algcl's, pixel for pixel), two shadowless lights, no antialiasing, ``+WT<cores>``;
* povray-sturm: the same with ``sturm`` (POV solves degrees above 4 by Sturm sequences either way,
  so the two differ only on quartics and below);
* surf and surf-bisection: surf's script with its default root finder (``bezier_all_roots``) and
  with ``root_finder = d_chain_bisection``, both at surf's default epsilon. surf's camera is fixed:
  the eye at (0, 0, spec_z), looking down -z with y up, pixel centres spanning exactly [-10, 10] on
  the plane z = 0. So the surface is moved instead: P is rewritten, exactly in rationals and then
  rounded to doubles once, in coordinates where algcl's eye, right, up and view direction are
  surf's (a rotation, a translation and a scaling about the eye, which leave every ray of the
  picture where it was), with spec_z chosen so that surf's pixel centres are algcl's. The view is
  then algcl's exactly, up to rounding; the clip sphere moves with the surface (``clip = sphere``,
  ``center_*``, ``radius``). Debian's surf draws with SURFALGGEO_NPROCESSORS worker threads; it
  is set to the number of cores (--threads), as is POV-Ray's +WT.

Rounds alternate the tools (algcl, algcl-cli, povray, povray-sturm, surf, surf-bisection, again)
and each figure is the median over --runs rounds of the wall-clock time per frame; a peer's time
is its whole process (start, parsing, rendering, writing the picture). A peer whose program is not
installed is skipped with a message.

Correctness: the reference is algcl's render in double precision with the descartes solver at
tolerance 1e-14. "wrong" is the fraction of all pixels whose hit/miss differs from the reference
(the peers' hit masks from POV's alpha channel, +UA, and from surf's black background; algcl's
from its depth). The pictures, the reference and a difference image per tool (red: a hit the
reference does not have, cyan: a hit missed) go to --images, with a contact sheet per surface.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from fractions import Fraction

import numpy as np

import algcl
from algcl.device import context_for

SURFACES = ["steiner", "kummer", "barth-sextic", "endrass-octic", "chmutov-16"]
TOOLS = ["algcl", "algcl-cli", "algcl-served", "povray", "povray-sturm", "surf", "surf-bisection"]
# POV-Ray 3.7 refuses order 36 ("Order of polynom is out of range") and 3.7.0.10 crashes on order 35;
# surf's manual page gives degree 30 (surf 1.0.6 drew x^n + y^n + z^n = 1 for n = 40 and 60 too).
POV_MAX_ORDER, SURF_MAX_DEGREE = 34, 30
REFERENCE = {"solver": "descartes", "precision": "double", "tolerance": 1e-14}
SURF_BINARIES = ("surf-alggeo-nox", "surf-alggeo", "surf")


# --- the view and the polynomial, as algcl has them -------------------------------------------
class View:
    """algcl's camera for a square image of *size* pixels: eye, unit right, up and forward
    vectors, the tangent of half the field of view, and the clip sphere."""

    def __init__(self, scene, size: int):
        camera, centre, radius = scene.camera(size, size)
        if not camera.perspective or scene.surface.dimension != 3:
            raise SystemExit("peers.py compares perspective views of 3-D surfaces only")
        self.size, self.centre, self.radius = size, np.asarray(centre, float), float(radius)
        self.E = np.asarray(camera.E, float)
        self.ahead = np.subtract(camera.R, camera.E)  # the image plane's centre, from the eye
        self.U, self.V = np.asarray(camera.U, float), np.asarray(camera.V, float)
        distance = np.linalg.norm(self.ahead)
        self.forward = self.ahead / distance
        self.right, self.up = self.U / np.linalg.norm(self.U), self.V / np.linalg.norm(self.V)
        self.tangent = np.linalg.norm(self.V) / distance
        square = math.isclose(np.linalg.norm(self.U), np.linalg.norm(self.V), rel_tol=1e-12)
        upright = abs(self.forward @ self.right) < 1e-12 and abs(self.forward @ self.up) < 1e-12
        self.look_at = square and upright  # surf's camera can express only such a view

    def light_directions(self):
        """algcl's default lights: a key light above-left of the viewer and a dimmer fill."""
        f, u, r = self.forward, self.up, self.right
        return [(-f + 0.9 * u - 0.6 * r, 0.8), (-f - 0.2 * u + 1.0 * r, 0.35)]


def exact_polynomial(scene) -> dict[tuple[int, int, int], Fraction]:
    return scene.surface.exact_polynomial(list(scene.params.values()))


def _number(value) -> str:
    return repr(float(value))


def _vector(v) -> str:
    return "<" + ", ".join(_number(x) for x in v) + ">"


def srgb(linear) -> list[int]:
    return [round(255 * (12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055)) for c in linear]


# --- POV-Ray -----------------------------------------------------------------------------------
def pov_scene(poly: dict, view: View, sturm: bool) -> str:
    """A POV-Ray 3.7 scene: P as a ``polynomial``, clipped to the clip sphere, seen by algcl's rays.

    POV's perspective ray through the image point (x, y) in [-1/2, 1/2]^2 (x to the right, y up)
    is direction + x right + y up, whatever the handedness, so algcl's R - E, 2U and 2V give its
    rays exactly (checked pixel for pixel against algcl on an off-centre sphere)."""
    order = max(sum(e) for e in poly)
    terms = ",\n  ".join(f"xyz({i},{j},{k}): {_number(c)}" for (i, j, k), c in sorted(poly.items()))
    lights = "\n".join(
        f"light_source {{ {_vector(view.centre + 1000 * view.radius * d / np.linalg.norm(d))}, "
        f"rgb {w} shadowless }}" for d, w in view.light_directions())
    sphere = f"sphere {{ {_vector(view.centre)}, {_number(view.radius)} }}"
    front, back = algcl.scene.DEFAULTS["front"], algcl.scene.DEFAULTS["back"]
    return f"""#version 3.7;
global_settings {{ assumed_gamma 1.0 }}
camera {{ perspective location {_vector(view.E)} direction {_vector(view.ahead)}
         right {_vector(2 * view.U)} up {_vector(2 * view.V)} }}
{lights}
polynomial {{ {order},
  {terms}
  {"sturm" if sturm else ""}
  texture {{ pigment {{ rgb {_vector(front)} }} finish {{ ambient 0.12 diffuse 1 specular 0.35 }} }}
  interior_texture {{ pigment {{ rgb {_vector(back)} }} finish {{ ambient 0.12 diffuse 1 specular 0.35 }} }}
  bounded_by {{ {sphere} }}
  clipped_by {{ bounded_by }}
}}
"""


# --- surf ------------------------------------------------------------------------------------
def surf_frame(poly: dict, view: View):
    """P in surf's coordinates, spec_z, the clip centre and radius there, and the world-to-surf map.

    World to surf: p' = k M (p - E) + (0, 0, S), M's rows algcl's right, up and backward vectors,
    S = 10 w / ((w - 1) tan(fov/2)) so that surf's pixel centres (x', y') = -10 + 20 i / (w - 1) on
    z' = 0 are algcl's, and k such that the clip centre c lands on z' = 0 (inside surf's working
    cube [-10, 10]^3: surf draws nothing outside it). The map is applied as p = c + M^T (p' - c') / k
    with c' the clip centre's image rounded to 12 decimals, so that a view looking at c puts it on
    surf's axis exactly (rounding noise there gives P' odd terms of size 1e-15 on symmetric surfaces,
    and surf 1.0.6 crashes on chmutov-16 with them). P'(p') = P(c + M^T (p' - c') / k) is expanded in
    exact rationals (each double taken as the rational it is), rounded once and scaled so that its
    largest coefficient is 1."""
    from sympy import QQ
    from sympy.polys.rings import ring

    w = view.size
    S = 10 * w / ((w - 1) * view.tangent)
    M = np.array([view.right, view.up, -view.forward])
    k = S / ((view.centre - view.E) @ view.forward)
    centre = np.round(k * M @ (view.centre - view.E) + np.array([0, 0, S]), 12) + 0.0
    R, *xyz = ring("x,y,z", QQ)
    rational = lambda v: QQ(Fraction(v).numerator, Fraction(v).denominator)  # noqa: E731
    images = []  # world coordinate i as a polynomial in surf's x', y', z'
    for i in range(3):
        m = [rational(float(M[j, i])) / rational(float(k)) for j in range(3)]
        images.append(R(rational(float(view.centre[i])))
                      + sum((m[j] * (xyz[j] - rational(float(centre[j]))) for j in range(3)), R(0)))
    powers = [[R(1)] for _ in range(3)]
    total = R(0)
    for exps, c in poly.items():
        term = R(QQ(c.numerator, c.denominator))
        for i, e in enumerate(exps):
            while len(powers[i]) <= e:
                powers[i].append(powers[i][-1] * images[i])
            term = term * powers[i][e]
        total += term
    coefficients = {e: Fraction(int(c.numerator), int(c.denominator)) for e, c in total.items()}
    largest = max(abs(c) for c in coefficients.values())
    rounded = {e: float(c / largest) for e, c in coefficients.items()}
    return {e: c for e, c in rounded.items() if c != 0}, S, centre, k * view.radius, (k, M)


def surf_script(poly: dict, view: View, root_finder: str | None, out: str) -> str:
    """A surf script drawing P (already in surf's coordinates, `surf_frame`) to the PPM *out*."""
    surface, S, centre, radius, (_, M) = poly
    terms = " + ".join(f"({_number(c)})" + "".join(f"*{v}^{e}" for v, e in zip("xyz", exps) if e)
                       for exps, c in sorted(surface.items()))
    lights = []
    for n, (d, w) in enumerate(view.light_directions(), 1):
        p = 1000 * M @ (d / np.linalg.norm(d))
        lights.append(f"light{n}_x = {_number(p[0])}; light{n}_y = {_number(p[1])}; "
                      f"light{n}_z = {_number(p[2])}; "
                      f"light{n}_vol = {round(100 * w)};")
    front, back = srgb(algcl.scene.DEFAULTS["front"]), srgb(algcl.scene.DEFAULTS["back"])
    finder = f"root_finder = {root_finder};" if root_finder else ""
    return f"""width = {view.size}; height = {view.size};
perspective = central; spec_z = {_number(S)};
clip = sphere; radius = {_number(radius)};
center_x = {_number(centre[0])}; center_y = {_number(centre[1])}; center_z = {_number(centre[2])};
{finder}
{chr(10).join(lights)}
ambient = 12; diffuse = 100; reflected = 35; smoothness = 40;
surface_red = {front[0]}; surface_green = {front[1]}; surface_blue = {front[2]};
inside_red = {back[0]}; inside_green = {back[1]}; inside_blue = {back[2]};
background_red = 0; background_green = 0; background_blue = 0;
surface = {terms};
draw_surface;
filename = "{out}";
color_file_format = ppm;
save_color_image;
"""


def read_ppm(path: str) -> np.ndarray:
    with open(path, "rb") as f:
        data = f.read()
    magic, width, height, _, pixels = data.split(maxsplit=4)
    w, h = int(width), int(height)
    return np.frombuffer(data[len(data) - w * h * 3:], np.uint8).reshape(h, w, 3)


def read_png(path: str, channels: int) -> np.ndarray:
    import OpenImageIO as oiio

    pixels = oiio.ImageBuf(path).get_pixels(oiio.UINT8)
    if pixels is None or pixels.ndim != 3 or pixels.shape[2] != channels:
        raise RuntimeError(f"{path}: expected a picture with {channels} channels")
    return pixels


def write_png(path: str, rgb: np.ndarray) -> None:
    import OpenImageIO as oiio

    rgb = np.ascontiguousarray(rgb, np.uint8)
    out = oiio.ImageOutput.create(path)
    out.open(path, oiio.ImageSpec(rgb.shape[1], rgb.shape[0], rgb.shape[2], oiio.UINT8))
    out.write_image(rgb)
    out.close()


# --- running -------------------------------------------------------------------------------------
def timed(command: list[str], cwd: str, env: dict | None = None) -> float:
    start = time.perf_counter()
    proc = subprocess.run(command, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                          env=env)
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{command[0]} failed ({proc.returncode}): {proc.stderr.strip()[-400:]}")
    return elapsed


def start_server(cli: str, work: str, idle: float = 3600) -> tuple[dict, object]:
    """Start the server that renders start, as a user's second `algcl render` in a row does (two
    untimed 8x8 renders, ALGCL_NO_SERVER unset; one already running for these settings is stopped
    first), and wait until it listens: the environment of the renders it serves, and a function that
    stops it."""
    from algcl.server import socket_path

    env = {k: v for k, v in os.environ.items() if k != "ALGCL_NO_SERVER"}
    subprocess.run([cli, "serve", "--stop"], capture_output=True, env=env)
    log = socket_path(env).with_suffix(".log")
    with contextlib.suppress(OSError):
        log.unlink()
    for _ in range(2):
        timed([cli, "render", "sphere", "--size", "8x8", "-o", os.path.join(work, "start-server.png")], work,
              {**env, "ALGCL_SERVER_IDLE": str(idle)})
    deadline = time.monotonic() + 60
    while not (log.exists() and "algcl: serving render at" in log.read_text()):
        if time.monotonic() > deadline:
            raise SystemExit(f"no server started by `algcl render` within 60 s (its log: {log}; none starts "
                             "where ALGCL_SERVER_IDLE is 0, a setting names a relative path, or two of the "
                             "user's other servers run)")
        time.sleep(0.05)
    return env, lambda: subprocess.run([cli, "serve", "--stop"], capture_output=True, env=env)


def peers_available() -> dict[str, str | None]:
    surf = next((shutil.which(b) for b in SURF_BINARIES if shutil.which(b)), None)
    return {"povray": shutil.which("povray"), "surf": surf}


class Surface:
    """One surface's tools, each a function that renders a frame and returns (seconds, rgb, mask)."""

    def __init__(self, name: str, size: int, work: str, binaries: dict, threads: int):
        self.name, self.size, self.work, self.threads = name, size, work, threads
        self.label = os.path.basename(name).removesuffix(".eq")  # names the files
        self.scene = algcl.load(name)
        self.view = View(self.scene, size)
        self.poly = exact_polynomial(self.scene)
        self.degree = max(sum(e) for e in self.poly)
        self.tools = {"algcl": self.algcl, "algcl-cli": self.algcl_cli, "algcl-served": self.algcl_served}
        self.skipped = {}
        cli = shutil.which("algcl") or os.path.join(os.path.dirname(sys.executable), "algcl")
        self.cli = cli if os.path.exists(cli) else None
        if self.cli is None:
            for tool in ("algcl-cli", "algcl-served"):
                self.skipped[tool] = "the algcl command is not on PATH"
                del self.tools[tool]
        pov, surf = binaries["povray"], binaries["surf"]
        if pov is None:
            self.skipped["povray"] = self.skipped["povray-sturm"] = "povray is not installed"
        elif self.degree > POV_MAX_ORDER:
            self.skipped["povray"] = self.skipped["povray-sturm"] = f"degree above POV's {POV_MAX_ORDER}"
        else:
            for sturm in (False, True):
                path = os.path.join(work, f"{self.label}{'-sturm' * sturm}.pov")
                with open(path, "w") as f:
                    f.write(pov_scene(self.poly, self.view, sturm))
                self.tools["povray" + "-sturm" * sturm] = self._pov(pov, path)
        if surf is None:
            self.skipped["surf"] = self.skipped["surf-bisection"] = "surf (surf-alggeo) is not installed"
        elif self.degree > SURF_MAX_DEGREE:
            self.skipped["surf"] = self.skipped["surf-bisection"] = f"degree above surf's {SURF_MAX_DEGREE}"
        elif not self.view.look_at:
            self.skipped["surf"] = self.skipped["surf-bisection"] = "surf cannot express this camera"
        else:
            frame = surf_frame(self.poly, self.view)
            for tool, finder in (("surf", None), ("surf-bisection", "d_chain_bisection")):
                out = os.path.join(work, f"{self.label}-{tool}.ppm")
                path = os.path.join(work, f"{self.label}-{tool}.pic")
                with open(path, "w") as f:
                    f.write(surf_script(frame, self.view, finder, out))
                self.tools[tool] = self._surf(surf, path, out)
        self.scene.render(size, size)  # build the program: later renders find it warm

    def reference(self):
        img = self.scene.render(self.size, self.size, **REFERENCE)
        return _rgb8(img), img.hits

    def algcl(self):
        start = time.perf_counter()
        img = self.scene.render(self.size, self.size)
        return time.perf_counter() - start, _rgb8(img), img.hits

    def algcl_cli(self, served: bool = False):
        """The `algcl render` process: its own (ALGCL_NO_SERVER), or served (`start_server`)."""
        out = os.path.join(self.work, f"{self.label}-algcl-{'served' if served else 'cli'}.png")
        name = os.path.abspath(self.name) if os.path.exists(self.name) else self.name
        env = {k: v for k, v in os.environ.items() if k != "ALGCL_NO_SERVER"}
        env = env if served else {**env, "ALGCL_NO_SERVER": "1"}
        seconds = timed([self.cli, "render", name, "--size", f"{self.size}x{self.size}", "-o", out],
                        self.work, env)
        rgb = read_png(out, 3)  # 8-bit sRGB without alpha: the hits are where it is not the background
        return seconds, rgb, (rgb != srgb(algcl.scene.DEFAULTS["background"])).any(axis=2)

    def algcl_served(self):
        return self.algcl_cli(served=True)

    def _pov(self, binary: str, path: str):
        out = path[:-4] + ".png"
        command = [binary, f"+I{path}", f"+O{out}", f"+W{self.size}", f"+H{self.size}", "+UA", "+FN",
                   "-D", "-A", "-P", f"+WT{self.threads}", "-GA"]

        def run():
            seconds = timed(command, self.work)
            rgba = read_png(out, 4)
            return seconds, rgba[..., :3], rgba[..., 3] > 0
        return run

    def _surf(self, binary: str, path: str, out: str):
        env = {**os.environ, "SURFALGGEO_NPROCESSORS": str(self.threads)}

        def run():
            seconds = timed([binary, "-q", path], self.work, env)
            rgb = read_ppm(out)
            return seconds, rgb, rgb.any(axis=2)
        return run


def _rgb8(img) -> np.ndarray:
    c = np.clip(img.rgba[..., :3], 0, 1)
    encoded = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
    return np.round(255 * encoded).astype(np.uint8)


def difference(mask: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Grey: both hit; red: a hit the reference lacks; cyan: a reference hit missed."""
    out = np.zeros(mask.shape + (3,), np.uint8)
    out[mask & reference] = 90
    out[mask & ~reference] = (255, 0, 0)
    out[~mask & reference] = (0, 255, 255)
    return out


def sheet(panels: list[np.ndarray], columns: int, cell: int = 256) -> np.ndarray:
    """Panels shrunk to cell x cell (nearest pixel), laid out in rows of *columns*."""
    rows = math.ceil(len(panels) / columns)
    out = np.full((rows * cell, columns * cell, 3), 255, np.uint8)
    for n, p in enumerate(panels):
        pick = (np.arange(cell) * p.shape[0]) // cell
        r, c = divmod(n, columns)
        out[r * cell:(r + 1) * cell, c * cell:(c + 1) * cell] = p[pick][:, pick]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--surfaces", nargs="+", default=SURFACES)
    ap.add_argument("--tools", nargs="+", default=TOOLS, choices=TOOLS)
    ap.add_argument("--threads", type=int, default=os.cpu_count(),
                    help="POV-Ray's +WT and surf's SURFALGGEO_NPROCESSORS (default: the cores)")
    ap.add_argument("--images", default="/tmp/algcl-peers", help="where the pictures go")
    ap.add_argument("--json", help="add the run to this file (docs/results/peers-*.json's layout; created "
                                   "if absent)")
    args = ap.parse_args()
    started, rows = time.strftime("%Y-%m-%d %H:%M"), []

    os.makedirs(args.images, exist_ok=True)
    binaries = peers_available()
    for name, path in binaries.items():
        if path is None:
            print(f"# {name} is not installed: skipped (apt-get install povray surf-alggeo-nox)")
    dev = context_for(None).devices[0]
    print(f"# {time.strftime('%Y-%m-%d')}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores; algcl on {dev.name.strip()} ({dev.max_compute_units} compute units, "
          f"{dev.platform.name.strip()} {dev.driver_version}); {args.size}x{args.size}")
    print(f"# seconds per frame: median of {args.runs} alternating rounds of wall-clock time; a peer's "
          "time is its whole process (start, parse, render, write); algcl is Scene.render on a warm "
          "program, algcl-cli the `algcl render` process of its own, algcl-served that process served by "
          "the server an earlier render started")
    print("# wrong: fraction of all pixels whose hit/miss differs from the reference, algcl in double "
          "precision with the descartes solver at tolerance 1e-14 (surf: P moved into surf's fixed "
          "camera frame, same rays)")
    print(f"# POV-Ray with +WT{args.threads}, surf with SURFALGGEO_NPROCESSORS={args.threads}; algcl / tool "
          "is the ratio of median times (0.1 or less: algcl at least 10x faster)")
    print("| surface | degree | tool | s/frame (median) | min | max | algcl / tool | tool / algcl "
          "| algcl-cli / tool | algcl-served / tool | wrong pixels |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    stop = None
    if "algcl-served" in args.tools and shutil.which("algcl"):
        # The server renders start, for the algcl-served rounds, ended with the benchmark.
        with tempfile.TemporaryDirectory(prefix="algcl-peers-") as work:
            stop = start_server(shutil.which("algcl"), work)[1]
    try:
        measure(args, binaries, rows)
    finally:
        if stop is not None:
            stop()
    print(f"# pictures in {args.images}: NAME-TOOL.png, NAME-TOOL-diff.png (red: extra hit, cyan: "
          "missed hit), NAME-sheet.png (reference, then the tools; their differences below)")
    if args.json:
        device = f"{dev.name.strip()} ({dev.platform.name.strip()} {dev.driver_version})"
        add_run(args.json, {"date": started, "commit": _commit(), "device": device, "rows": rows,
                            "command": "python benchmarks/peers.py " + " ".join(sys.argv[1:])})


def measure(args, binaries: dict, rows: list[dict]) -> None:
    """The rounds of every surface and tool: the table's rows printed, and added to *rows*."""
    with tempfile.TemporaryDirectory(prefix="algcl-peers-") as work:
        for name in args.surfaces:
            s = Surface(name, args.size, work, binaries, args.threads)
            for tool, why in s.skipped.items():
                if tool in args.tools:
                    print(f"# {name}: {tool} skipped: {why}")
            tools = [t for t in args.tools if t in s.tools]
            ref_rgb, ref = s.reference()
            times: dict[str, list[float]] = {t: [] for t in tools}
            pictures = {}
            for _ in range(args.runs):
                for tool in list(tools):
                    try:
                        seconds, rgb, mask = s.tools[tool]()
                    except RuntimeError as exc:  # a peer that crashes on this surface
                        print(f"# {name}: {tool} failed, left out: {exc}")
                        tools.remove(tool)
                        continue
                    times[tool].append(seconds)
                    pictures.setdefault(tool, (rgb, mask))
            ours, cli, served = (statistics.median(times[t]) if t in times else math.nan for t in TOOLS[:3])
            panels, diffs = [ref_rgb], [difference(ref, ref)]
            write_png(os.path.join(args.images, f"{s.label}-reference.png"), ref_rgb)
            for tool in tools:
                rgb, mask = pictures[tool]
                rgb = np.where(mask[..., None], rgb, ref_rgb[0, 0])  # one background for all
                wrong = np.count_nonzero(mask != ref) / ref.size
                med = statistics.median(times[tool])
                print(f"| {name} | {s.degree} | {tool} | {med:.3f} | {min(times[tool]):.3f} | "
                      f"{max(times[tool]):.3f} | {ours / med:.3f} | {med / ours:.1f}x | {cli / med:.2f} | "
                      f"{served / med:.2f} | {wrong:.5f} |", flush=True)
                rows.append({"surface": name, "degree": s.degree, "tool": tool, "median_s": round(med, 4),
                             "min_s": round(min(times[tool]), 4), "max_s": round(max(times[tool]), 4),
                             "algcl_over_tool": round(ours / med, 4), "tool_over_algcl": round(med / ours, 2),
                             "algcl_cli_over_tool": round(cli / med, 3),
                             "algcl_served_over_tool": round(served / med, 3), "wrong_pixels": wrong})
                write_png(os.path.join(args.images, f"{s.label}-{tool}.png"), rgb)
                write_png(os.path.join(args.images, f"{s.label}-{tool}-diff.png"), difference(mask, ref))
                panels.append(rgb)
                diffs.append(difference(mask, ref))
            write_png(os.path.join(args.images, f"{s.label}-sheet.png"), sheet(panels + diffs, len(panels)))


def _commit() -> str:
    """The checkout's commit, with "+" where its tree has changes; "" outside a git checkout."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""
    return head + ("+" if dirty else "")


def add_run(path: str, run: dict) -> None:
    """Append *run* to the runs of the data file *path* (made with a header if absent)."""
    import json

    data = {"what": "algcl against POV-Ray and surf (benchmarks/peers.py); ratios are tool time / algcl "
                    "time (Scene.render on a warm program)", "machine": f"{platform.machine()}, "
            f"{os.cpu_count()} cores", "runs": []}
    if os.path.exists(path):
        with open(path) as f:
            data = json.load(f)
    data["runs"].append(run)
    with open(path + ".tmp", "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    os.replace(path + ".tmp", path)


if __name__ == "__main__":
    main()
