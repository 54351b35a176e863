"""The ``algcl`` command: render, sweep, compile, devices, surfaces.

User mistakes end in one clear message and a non-zero exit status, never a traceback:
1 for an error, 2 for a malformed command line, 130 for Ctrl-C.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import time
import warnings
from pathlib import Path

from .errors import AlgclError

# Whether this process is the `algcl` command's own (`run`), which ends with the command: a render
# there may leave out the platforms its default device does not need (`algcl.device.default_only`).
_own_process = False

EXAMPLES = """\
examples:
  algcl render surfaces/kummer.eq -o kummer.exr
  algcl render kummer-family --param mu=1.5 --size 1024x768 -o kummer.png
  algcl render barth-sextic --solver descartes --precision float -o barth.png
  algcl sweep kummer-family --param mu=0.9:1.6:24 -o frames/mu_{i:03d}.exr --sheet sheet.png
  algcl compile steiner            # generated OpenCL and operation counts
  algcl compile steiner --kernel   # the whole program a device builds
  algcl devices
  algcl bench --size 256 --runs 3  # Mrays/s per surface, solver and precision
  algcl bench --device all         # every device side by side: rates, builds, peaks, pixels differing
  algcl accuracy steiner --runs 3  # error against certified roots vs speed (pip install 'algcl[accuracy]')
  algcl surfaces
  algcl --version

A surface is an .eq file (see docs/eq-format.md) or the name of a shipped one (algcl surfaces).
"""


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 512x512, not '{text}'") from None
    if not (1 <= w <= 32768 and 1 <= h <= 32768):
        raise argparse.ArgumentTypeError(f"width and height must be from 1 to 32768, not '{text}'")
    return w, h


def _param(text: str) -> tuple[str, float]:
    name, eq, value = text.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not eq or not name.strip() or not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"a parameter is NAME=NUMBER with a finite number, not '{text}'")
    return name.strip(), number


def _param_or_sweep(text: str) -> tuple[str, float | tuple[float, float, int]]:
    """NAME=VALUE, or NAME=START:STOP:COUNT for the parameter a sweep runs over."""
    name, _, value = text.partition("=")
    if value.count(":") != 2:
        return _param(text)
    start, stop, count = value.split(":")
    try:
        start, stop, count = float(start), float(stop), int(count)
    except ValueError:
        count = 0
    if not name.strip() or count < 1 or not (math.isfinite(start) and math.isfinite(stop)):
        raise argparse.ArgumentTypeError(f"a sweep is NAME=START:STOP:COUNT with finite numbers and a "
                                         f"count from 1, such as mu=0.9:1.6:24, not '{text}'")
    return name.strip(), (start, stop, count)


ALPHA_HELP = ("the alpha channel: premultiplied (OpenEXR's convention, the default for .exr), straight "
              "(PNG's), or opaque (over the background, no alpha: the default for .png and other 8-bit "
              "formats); --alpha alone gives the format's own: premultiplied in EXR, straight in PNG")


def _alpha(text: str) -> str:
    from .write import ALPHAS

    if text not in (*ALPHAS, "channel"):
        raise argparse.ArgumentTypeError(f"--alpha is one of {', '.join(ALPHAS)}, not '{text}'")
    return text


def alpha_for(path: str, alpha: str | None) -> str | None:
    """The --alpha choice for the file *path*: None (the format's default), a word of
    `algcl.write.ALPHAS`, or for a bare --alpha the format's own alpha channel."""
    from .write import FLOAT_FORMATS

    if alpha == "channel":
        return "premultiplied" if Path(path).suffix.lower() in FLOAT_FORMATS else "straight"
    return alpha


def _columns(text: str) -> int:
    try:
        columns = int(text)
    except ValueError:
        columns = 0
    if columns < 1:
        raise argparse.ArgumentTypeError(f"the contact sheet's columns must be a whole number from 1, "
                                         f"not '{text}'")
    return columns


def _once(params: list[tuple[str, object]]) -> None:
    """Refuse a parameter given twice with --param: one of the values would be silently dropped."""
    seen: dict[str, object] = {}
    for name, value in params:
        if name in seen:
            shown = [":".join(f"{x:g}" for x in v) if isinstance(v, tuple) else f"{v:g}"
                     for v in (seen[name], value)]
            raise AlgclError(f"parameter '{name}' is given twice (--param {name}={shown[0]} and "
                             f"--param {name}={shown[1]}); give each parameter once")
        seen[name] = value


def version() -> str:
    """algcl's version: the installed distribution's; without one (a checkout that was never
    installed) the package's own ``__version__``, saying so, and saying so too where the two differ
    (this copy is not the installed one, or was changed since it was installed)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as installed

    from .version import __version__

    try:
        found = installed("algcl")
    except PackageNotFoundError:
        return f"{__version__} (not installed)"
    if found != __version__:
        return f"{__version__} (the installed algcl's metadata says {found})"
    return found


class _VersionAction(argparse.Action):
    """``--version``: prints ``algcl VERSION`` and exits. The version is looked up only when asked
    (`importlib.metadata` and the distribution's lookup are no part of a render's process)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="show algcl's version and exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        sys.stdout.write(f"algcl {version()}\n")
        parser.exit()


def _parser() -> argparse.ArgumentParser:
    from .program import PRECISIONS, SOLVERS

    ap = argparse.ArgumentParser(prog="algcl", description="Ray tracing algebraic surfaces with OpenCL.",
                                 epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action=_VersionAction)
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def run_options(p):
        p.add_argument("--solver", choices=("auto", *SOLVERS), help="root finder (default: auto)")
        p.add_argument("--precision", choices=PRECISIONS, help="default: double where the device has it")
        p.add_argument("--device", help="OpenCL device: P:D index or part of its name (see `algcl devices`)")

    def effect_options(p):
        p.add_argument("--aa", type=int, metavar="N", help="N x N samples a pixel (default: 1)")
        p.add_argument("--mode", choices=("shaded", "depth", "normals", "mask"), help="what the pixels show")
        p.add_argument("--shadows", choices=("on", "off"), help="hard shadows (default: the file's, or off)")

    def alpha_option(p):
        p.add_argument("--alpha", type=_alpha, nargs="?", const="channel", metavar="MODE", help=ALPHA_HELP)

    r = sub.add_parser("render", help="render a surface to an image", epilog=EXAMPLES,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("surface", help=".eq file or shipped surface name")
    r.add_argument("-o", "--output", required=True, help="image file: .exr (all channels), .png, ...")
    r.add_argument("--size", type=_size, default=(512, 512), metavar="WxH", help="default: 512x512")
    r.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                   help="set a parameter (repeatable)")
    r.add_argument("--tolerance", type=float, help="root tolerance, relative to the clipped ray")
    r.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    run_options(r)
    effect_options(r)
    alpha_option(r)

    s = sub.add_parser("sweep", help="render one frame per value of a parameter", epilog=EXAMPLES,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("surface", help=".eq file or shipped surface name")
    s.add_argument("--param", type=_param_or_sweep, action="append", default=[],
                   metavar="NAME=START:STOP:COUNT",
                   help="the parameter to sweep (once); NAME=VALUE fixes another (repeatable)")
    s.add_argument("-o", "--output", metavar="PATTERN",
                   help="frame files, formatted with {i} (frame number) and {value}: frames/mu_{i:03d}.exr")
    s.add_argument("--sheet", metavar="IMAGE", help="a contact sheet of the frames, labelled")
    s.add_argument("--columns", type=_columns, metavar="N",
                   help="contact sheet columns, from 1 (default: about the square root of the frame count)")
    s.add_argument("--animation", metavar="FILE",
                   help="the frames as a .gif or .mp4 (pip install 'algcl[animation]')")
    s.add_argument("--fps", type=float, default=12.0, help="animation frames per second (default: 12)")
    s.add_argument("--size", type=_size, default=(256, 256), metavar="WxH", help="default: 256x256")
    s.add_argument("--tolerance", type=float, help="root tolerance, relative to the clipped ray")
    s.add_argument("--scheduler", metavar="ADDRESS", help="render on a Dask cluster, such as "
                   "tcp://host:8786 (pip install 'algcl[distributed]')")
    s.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    run_options(s)
    effect_options(s)
    alpha_option(s)

    c = sub.add_parser("compile", help="print the generated OpenCL and the operation counts")
    c.add_argument("surface", help=".eq file or shipped surface name")
    c.add_argument("--kernel", action="store_true", help="print the whole program, not just the surface")
    c.add_argument("--coefficients", choices=("auto", "expanded", "tree"), default="auto",
                   help="the ray coefficients expanded exactly (the paper's way), from the equation's "
                   "own tree per ray, or the cheaper of the two (default: auto)")
    run_options(c)
    effect_options(c)

    b = sub.add_parser("bench", help="benchmark OpenCL devices on a fixed suite of surfaces")
    b.add_argument("surfaces", nargs="*", help="surfaces (default: the suite in docs/performance.md)")
    b.add_argument("--size", type=int, help="frame width and height (default: 1024; 512 with several "
                   "devices)")
    b.add_argument("--runs", type=int, default=5, help="timed frames per case (default: 5)")
    b.add_argument("--solvers", default="auto", help="comma-separated, or 'all' (default: auto)")
    b.add_argument("--precisions", default="float,double", help="default: float,double")
    b.add_argument("--threads", help="re-run with PoCL capped at these thread counts, e.g. 1,2")
    b.add_argument("--degree-sweep", action="store_true", help="time per ray against degree 2..16")
    b.add_argument("--resolution-sweep", action="store_true", help="time per frame against size")
    b.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    b.add_argument("--device", help="OpenCL device: P:D index or part of its name; 'all', or several "
                   "separated by commas (pocl,intel), measures the devices side by side")
    a = sub.add_parser("accuracy", help="error against certified roots and speed, per solver, precision "
                       "and tolerance")
    a.add_argument("surfaces", nargs="*", help="surfaces (default: steiner, kummer, barth-sextic)")
    a.add_argument("--solvers", help="comma-separated (default: every solver that handles the degree)")
    a.add_argument("--precisions", default="float,double,mixed", help="default: float,double,mixed")
    a.add_argument("--tolerances", default="1e-3,1e-6,1e-9,1e-12", help="default: 1e-3,1e-6,1e-9,1e-12")
    a.add_argument("--rays", type=int, default=400, help="certified rays per surface (default: 400)")
    a.add_argument("--size", type=int, default=256, help="image width and height (default: 256)")
    a.add_argument("--runs", type=int, default=5, help="timed runs per setting (default: 5)")
    a.add_argument("-o", "--output", default="accuracy", metavar="PREFIX",
                   help="writes PREFIX.md, .csv, .json and .png (default: accuracy)")
    a.add_argument("--device", help="OpenCL device: P:D index or part of its name")
    a.add_argument("--quiet", action="store_true", help="no progress lines")
    d = sub.add_parser("devices", help="list OpenCL devices, each with whether it runs algcl's programs")
    d.add_argument("--probe", action="store_true",
                   help="probe every device (by default only until the default is found)")
    sub.add_parser("surfaces", help="list the shipped surfaces")
    from .server import IDLE_SECONDS

    v = sub.add_parser("serve", help="keep a resident process that later `algcl render` commands run in "
                       "(docs/performance.md: The command-line process)")
    v.add_argument("--idle", type=float, default=IDLE_SECONDS, metavar="SECONDS",
                   help=f"end after this long without a request (default: {IDLE_SECONDS:g})")
    v.add_argument("--stop", action="store_true", help="end the server for this environment's settings")
    v.add_argument("--all", action="store_true", help="with --stop: end each of the user's servers")
    return ap


def _render(args) -> None:
    from . import device
    from .scene import load
    from .write import check_alpha, check_writable

    _once(args.param)
    if _own_process and args.device is None and not os.environ.get("PYOPENCL_CTX"):
        device.default_only()  # one frame on the default device, then the process ends
    check_writable(args.output)  # before the work, not after it
    alpha = check_alpha(args.output, alpha_for(args.output, args.alpha))
    began = time.perf_counter()
    scene = load(args.surface)
    w, h = args.size
    image = scene.render(w, h, params=dict(args.param), solver=args.solver, precision=args.precision,
                         device=args.device, tolerance=args.tolerance, aa=args.aa, mode=args.mode,
                         shadows=args.shadows, progress=not args.quiet and sys.stderr.isatty())
    image.save(args.output, alpha)
    if not args.quiet:
        m = image.metadata
        # The frame is a program's first, so its time includes the device's first-launch set-up;
        # the total adds reading, compiling, building and writing.
        print(f"{args.output}: {w}x{h}, {image.hits.mean():.1%} of pixels hit, {m['solver']} solver, "
              f"{m['precision']}, {float(m['render_seconds']):.3f} s the frame (a first one), "
              f"{time.perf_counter() - began:.2f} s in all with the build, on {m['device']}", file=sys.stderr)


def _frame_paths(pattern: str, name: str, values: list[float]) -> list[str]:
    try:
        paths = [pattern.format(**{name: v}, i=i, value=v) for i, v in enumerate(values)]
    except (KeyError, IndexError, ValueError, AttributeError) as exc:
        raise AlgclError(f"{pattern}: not a usable output pattern ({type(exc).__name__}: {exc}); it takes "
                         "{i} and {value}, such as frames/mu_{i:03d}.exr") from None
    if len(set(paths)) < len(paths):
        raise AlgclError(f"{pattern}: the pattern gives several frames the same file; put {{i}} in it")
    return paths


def _make_frame_folder(path: str) -> None:
    """Create the folder of a frame file (a pattern such as frames/mu_{i:03d}.exr names a folder
    of frames), its parents included; an existing folder is left as it is."""
    folder = Path(path).parent
    if str(folder) in ("", ".") or folder.is_dir():
        return
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AlgclError(f"{path}: cannot create the folder {folder} ({exc.strerror})") from None


def _frames_written(paths: list[str]) -> str:
    """The frame files for a summary: each of one or two, else the first and last and how many."""
    if len(paths) <= 2:
        return ", ".join(paths)
    return f"{paths[0]} ... {paths[-1]} ({len(paths)} files)"


def _sweep(args) -> None:
    from .scene import load
    from .sweep import check_animation, connect, contact_sheet, iter_sweep, sweep_values, write_animation
    from .write import check_alpha, check_format, check_writable

    _once(args.param)
    swept = [(n, v) for n, v in args.param if isinstance(v, tuple)]
    if len(swept) != 1:
        raise AlgclError("give exactly one parameter to sweep, as --param NAME=START:STOP:COUNT "
                         "(such as mu=0.9:1.6:24)")
    if not (args.output or args.sheet or args.animation):
        raise AlgclError("nothing to write: give -o PATTERN for the frames, --sheet or --animation")
    name, (start, stop, count) = swept[0]
    values = sweep_values(start, stop, count)
    fixed = {n: v for n, v in args.param if n != name}
    # Every output is checked before the work, not after it.
    paths = _frame_paths(args.output, name, values) if args.output else []
    firsts: dict[tuple[str, str], str] = {}
    for path in paths:  # one frame per folder and format says it for all
        firsts.setdefault((str(Path(path).parent), Path(path).suffix), path)
    for path in firsts.values():
        check_alpha(path, alpha_for(path, args.alpha))
    if args.sheet:
        check_writable(args.sheet)
    if args.animation:
        check_animation(args.animation)
    scene = load(args.surface)
    # The frames' folders are made only once everything else has passed, just before the frames.
    for path in firsts.values():
        check_format(path)
        _make_frame_folder(path)
        check_writable(path)
    client = connect(args.scheduler) if args.scheduler else None
    w, h = args.size
    frames, written = [], 0
    began = time.perf_counter()
    try:
        it = iter_sweep(scene, name, values, w, h, client=client, params=fixed, solver=args.solver,
                        precision=args.precision, device=args.device, tolerance=args.tolerance,
                        aa=args.aa, mode=args.mode, shadows=args.shadows)
        if not args.quiet and sys.stderr.isatty():
            from tqdm import tqdm

            it = tqdm(it, total=len(values), unit="frame", leave=False, desc="sweeping")
        for i, image in enumerate(it):
            if paths:
                image.save(paths[i], alpha_for(paths[i], args.alpha))
                written += 1
            if args.sheet or args.animation:
                frames.append(image)
    except KeyboardInterrupt:
        # Unlike a render, a sweep may have written frames already: say how many.
        print(f"algcl: interrupted; {written} of {len(values)} frames were written", file=sys.stderr)
        raise SystemExit(130) from None
    finally:
        if client is not None:
            client.close()
    seconds = time.perf_counter() - began
    if args.sheet:
        contact_sheet(frames, columns=args.columns).save(args.sheet)
    animated = (w, h)
    if args.animation:
        animated = write_animation(frames, args.animation, args.fps)
    if not args.quiet:
        m = image.metadata
        padded = (f"{args.animation} (padded to {animated[0]}x{animated[1]}: H.264 needs even sizes)"
                  if args.animation and animated != (w, h) else args.animation)
        outputs = ", ".join(filter(None, [_frames_written(paths), args.sheet, padded]))
        print(f"{outputs}: {len(values)} frames {w}x{h}, {name} from {start:g} to {stop:g}, "
              f"in {seconds:.2f} s ({1000 * seconds / len(values):.0f} ms a frame), {m['solver']} solver, "
              f"{m['precision']}, on {args.scheduler or m['device']}", file=sys.stderr)


def _effect_overrides(args) -> dict:
    """The effect options given on the command line, as render overrides (None: the file's)."""
    return {"aa": args.aa, "mode": args.mode, "shadows": args.shadows}


def _compile(args) -> None:
    from .scene import load

    scene = load(args.surface, args.coefficients)
    s = scene.surface
    # The program `algcl render FILE` builds with the same options: the file's view and effects.
    program = scene.render_program(solver=args.solver, precision=args.precision, device=args.device,
                                   lanes=None, **_effect_overrides(args))
    solver = program.solver
    print(program.text if args.kernel else s.code)
    print(f"/* {scene.source.filename}: degree {s.degree} in {s.dimension} coordinates "
          f"({', '.join(s.variables)}); parameters: {', '.join(s.params) or 'none'}; solver: {solver}")
    factors = ", ".join(f"degree {d}" + (f" (to the power {e} in P: drawn once)" if e > 1 else "")
                        for d, e in zip(s.part_degrees, s.multiplicities))
    print(f"   irreducible factors, each intersected on its own: {factors}")
    for part, count in (("coefficients", "expanded"), ("gradient", "gradient")):
        before, after = s.counts[count]["before"], s.counts[count]["after"]
        saved = 100 * (before - after) / before if before else 0
        print(f"   {part}: {before} arithmetic operations expanded, {after} after CSE ({saved:.0f}% fewer)")
    print(f"   {_coefficient_forms(s)}\n*/")


def _coefficient_forms(s) -> str:
    """Which coefficient form the compiler emitted, why, and both forms' operation counts."""
    from .compiler import TREE_MARGIN, TREE_OP_WEIGHT

    expanded = s.counts["expanded"]["after"]
    if "tree" not in s.counts:
        return (f"coefficient form: expanded ({expanded} operations; the tree form applies only where P "
                "is one irreducible factor, without a power, times a rational constant)")
    tree = s.counts["tree"]["after"]
    form = s.coefficient_forms[0]
    why = (f"asked for with --coefficients {s.coefficients}" if s.coefficients != "auto" else
           f"auto: {TREE_MARGIN:g} x {TREE_OP_WEIGHT:g} x tree {'<' if form == 'tree' else '>='} expanded")
    return f"coefficient form: {form} ({why}); operations: expanded {expanded} after CSE, tree {tree}"


def _bench(args) -> None:
    import json

    from .bench import bench, parse_threads, report
    from .program import PRECISIONS, SOLVERS
    from .write import atomic_text, check_folder

    solvers = list(SOLVERS) if args.solvers == "all" else args.solvers.split(",")
    for name in solvers:
        if name not in SOLVERS and name != "auto":
            raise AlgclError(f"unknown solver '{name}' (known: auto, {', '.join(SOLVERS)})")
    precisions = args.precisions.split(",")
    for name in precisions:
        if name not in PRECISIONS:
            raise AlgclError(f"unknown precision '{name}' (known: {', '.join(PRECISIONS)})")
    if args.json:
        check_folder(args.json)  # before the work, not after it
    if args.device and (args.device.strip().lower() == "all" or "," in args.device):
        result = _bench_devices(args, solvers, precisions)
    else:
        threads = parse_threads(args.threads) if args.threads else (None,)
        size = 1024 if args.size is None else args.size
        result = bench(args.surfaces or None, size, args.runs, solvers, precisions, args.device,
                       threads, args.degree_sweep, args.resolution_sweep)
        print(report(result))
    if args.json:
        atomic_text(args.json, json.dumps(result, indent=1))


def _bench_devices(args, solvers: list[str], precisions: list[str]) -> dict:
    """``algcl bench --device all`` (or a list of devices): the devices side by side; the result."""
    import shlex

    from .bench import DEVICE_SIZE, bench_devices, devices_table

    single = [flag for flag, given in (("--threads", args.threads), ("--degree-sweep", args.degree_sweep),
                                       ("--resolution-sweep", args.resolution_sweep)) if given]
    if single:
        shown = " and ".join(single)
        verb = "work" if len(single) > 1 else "works"
        raise AlgclError(f"{shown} {verb} on one device only, not with --device {args.device}: name one "
                         f"device, or leave out {shown}")
    size = DEVICE_SIZE if args.size is None else args.size
    result = bench_devices(args.surfaces or None, size, args.runs, solvers, precisions,
                           args.device, command=shlex.join(["algcl", *args.argv]))
    print(devices_table(result))
    return result


def _accuracy(args) -> None:
    from .accuracy import accuracy, parse_list, require_extras, table, write_outputs
    from .program import SOLVERS
    from .write import check_folder

    require_extras()
    solvers = parse_list(args.solvers, "solvers") if args.solvers else None
    for name in solvers or []:
        if name not in SOLVERS and name != "auto":
            raise AlgclError(f"unknown solver '{name}' (known: auto, {', '.join(SOLVERS)})")
    check_folder(args.output + ".md")  # before the work, not after it
    log = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    result = accuracy(args.surfaces or None, solvers=solvers,
                      precisions=parse_list(args.precisions, "precisions"),
                      tolerances=parse_list(args.tolerances, "tolerances", float), rays=args.rays,
                      size=args.size, runs=args.runs, device=args.device, log=log)
    print(table(result))
    paths = write_outputs(result, args.output)
    if not args.quiet:
        print(f"{', '.join(paths)}: {len(result['rows'])} settings in {result['seconds']:.0f} s",
              file=sys.stderr)


def _devices(probe_all: bool = False) -> None:
    from .device import devices_report

    print(devices_report(probe_all))


def main(argv: list[str] | None = None) -> int:
    """Run the ``algcl`` command line (*argv*: its arguments, default ``sys.argv[1:]``); returns the
    exit status.

    >>> main(["surfaces"])  # doctest: +ELLIPSIS
    barth-sextic     Barth's sextic...
    sphere           The unit sphere...
    0
    """
    try:
        args = _parser().parse_args(argv)
        args.argv = list(sys.argv[1:] if argv is None else argv)  # the command, as run, for reports
    except KeyboardInterrupt:
        print("algcl: interrupted; nothing was written", file=sys.stderr)
        return 130
    warnings.simplefilter("always")
    warnings.showwarning = lambda msg, *a, **k: print(f"algcl: warning: {msg}", file=sys.stderr)
    from .progress import is_reporting, reporting

    # A stage of the surface compiler that runs over a second says so on stderr (not with --quiet;
    # a caller's own reporting block is kept).
    quiet = getattr(args, "quiet", False) or is_reporting()
    from .device import EVERY_PLATFORM, DefaultMoved

    try:
        with contextlib.nullcontext() if quiet else reporting():
            return _run(args)
    except DefaultMoved:
        # The platforms left out cannot be listed in this process any more: the same command again,
        # in this process's place, listing every platform (nothing is written before the frame).
        sys.stdout.flush()
        sys.stderr.flush()
        os.environ[EVERY_PLATFORM] = "1"
        os.execv(sys.executable, [sys.executable, "-m", "algcl.cli", *args.argv])
    except AlgclError as exc:
        print(f"algcl: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("algcl: interrupted; nothing was written", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


def _serve(args) -> int:
    global _own_process
    from . import server

    if args.stop:
        if not server.stop(args.all):
            whose = "this user in this folder of sockets" if args.all else "this environment's settings"
            print(f"algcl: no server runs for {whose}", file=sys.stderr)
        return 0
    if args.all:
        raise AlgclError("--all goes with --stop")
    server.check_idle(args.idle, "--idle")
    _own_process = False  # the renders served are not the process's only work
    return server.serve(main, args.idle)


def _run(args) -> int:
    """Carry out the parsed command; its exit status."""
    if args.command == "render":
        _render(args)
    elif args.command == "sweep":
        _sweep(args)
    elif args.command == "compile":
        _compile(args)
    elif args.command == "bench":
        _bench(args)
    elif args.command == "accuracy":
        _accuracy(args)
    elif args.command == "devices":
        _devices(args.probe)
    elif args.command == "serve":
        return _serve(args)
    else:
        from .sources import shipped_surfaces, surface_title

        for path in shipped_surfaces():
            print(f"{path.stem:16s} {surface_title(path)}")
    return 0


def run() -> None:
    """The ``algcl`` command's entry point: `main`, then the process ends with its status at once,
    once its output is flushed, without the interpreter's clean-up (freeing every module, and
    pyopencl's contexts, which waits on the OpenCL driver). Everything algcl writes is complete
    and closed by then. Where flushing fails, or a thread of Python's other than this one is still
    running, the interpreter ends the process as usual instead (it reports the failure, it waits
    for the thread). A render without ``--device`` lists only the platforms its default device
    needs (`algcl.device.default_only`). Where ``algcl serve`` runs with this environment's settings,
    a render is sent to it instead (`algcl.server`), and this process loads neither numpy nor
    pyopencl; where none runs, a render that succeeds shortly after another with the same settings
    starts one for the next (`algcl.server.start_in_background`)."""
    import threading

    global _own_process
    _own_process = True
    from .server import auto_idle_seconds, command_socket, forward, start_in_background

    environ = dict(os.environ)  # as the command found it: the settings a server for it must have
    argv = sys.argv[1:]
    if argv[:1] == ["render"]:
        try:
            auto_idle_seconds(environ)
        except AlgclError as exc:
            print(f"algcl: error: {exc}", file=sys.stderr)
            sys.exit(1)
    began = time.time()
    try:
        path = command_socket(argv, environ)  # before any library loads: the process's own settings
    except OSError:
        path = None
    served = forward(argv, path)  # a server for this environment's settings runs the command
    status = main() if served is None else served
    if served is None and status == 0:
        try:
            start_in_background(path, environ, began)
        except (Exception, KeyboardInterrupt):  # noqa: BLE001 - optional: the command itself is done
            pass
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except BaseException:  # noqa: BLE001 - the interpreter's own ending reports it
        sys.exit(status)
    if any(t is not threading.main_thread() and t.is_alive() and not t.daemon for t in threading.enumerate()):
        sys.exit(status)
    os._exit(status)


if __name__ == "__main__":
    run()
