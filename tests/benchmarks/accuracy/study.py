#!/usr/bin/python3
"""study.py: accuracy against wall time of the single-particle sedimentation and the constant
porosity block, over the fluid resolution h/d, the time-step safety factor, one-way against
two-way coupling, explicit against semi-implicit drag and the SPH kernel.

Every point of the sweep is a copy of cases/singleParticleSedimentation or
cases/constantPorosityBlock (its constant/ and system/) in the work directory, changed with
sphdemDictionary, then sphdemSeed -> sphdemRun -> sphdemPost -noCheck, each with its log in
log.<tool> there. Recorded per point: the error against theory from the function object's
summary.json (sedimentation: errorAfter = max |v - v_theory|/u_t after t_d; porousBlock: the
relative error of the block's mean velocity), the wall time of sphdemRun (time.perf_counter
around the process) and its CPU time (user + system), the number of steps from log.sphdemRun
and the OpenMP thread count.

The point's parameters, as dictionary entries:
  h/d       system/seedDict fluid/spacing = (h/d) d / hFactor (d from constant/grainProperties,
            hFactor from system/sphSchemes, 1.5 by default: h = 1.5 x spacing)
  safety    system/sphSchemes timeStep/safety (multiplies every stability limit)
  coupling  oneWay: 'twoWay' removed from constant/physicsProperties effects
  drag      semiImplicit: constant/physicsProperties drag/implicit true
  kernel    system/sphSchemes kernel (wendlandC2, cubicSpline)
A combination the solver refuses is not run and is recorded as 'skipped': semi-implicit drag
with a rigid block (constant/grainProperties motion rigid), i.e. the porous block.

A tool failing for one point is recorded in the CSV (status 'failed: <tool> exit N') and the
sweep goes on. Outputs (in -out DIR): accuracy.csv (one row per point), accuracy.png (error
against wall time, log-log, the Pareto front of each case as a step line), accuracy.txt (the
table printed at the end, with the totals and the machine).

Exit status: 0 when every point ran (or was skipped on purpose), 3 when some point failed,
1 on a usage error.
"""

import argparse
import csv
import datetime
import fnmatch
import json
import math
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]                      # tests/benchmarks/accuracy -> the repository

#: The two cases of the study: short name -> (case directory under cases/, label for the plot).
CASES = {
    "sps": ("singleParticleSedimentation", "single particle"),
    "block": ("constantPorosityBlock", "porous block (eps = 0.8)"),
}

#: Baseline of the one-at-a-time variations.
BASELINE = dict(safety=1.0, coupling="twoWay", drag="explicit", kernel="wendlandC2")

CSV_COLUMNS = ["case", "h_over_d", "safety", "coupling", "drag", "kernel", "error", "wall_s",
               "steps", "threads", "status", "workdir", "error_signed", "cpu_s", "note"]

DEFAULT_WORK = Path("/tmp/sphdem-accuracy")
QUICK_WORK = Path("/tmp/sphdem-accuracy-quick")


class StudyError(Exception):
    """A problem with the command line or the environment: message, exit 1."""


# ---- the points of a sweep -----------------------------------------------------------------------

@dataclass(frozen=True)
class Point:
    """One simulation of the sweep."""
    case: str                       # key of CASES
    h_over_d: float
    safety: float = BASELINE["safety"]
    coupling: str = BASELINE["coupling"]      # oneWay | twoWay
    drag: str = BASELINE["drag"]              # explicit | semiImplicit
    kernel: str = BASELINE["kernel"]          # wendlandC2 | cubicSpline
    end_time: float = None                    # None: the case's own endTime

    @property
    def case_dir(self):
        return CASES[self.case][0]

    @property
    def id(self):
        """A name usable as a directory and in -points patterns, e.g.
        sps-hd3-s1-twoWay-explicit-wendlandC2."""
        return (f"{self.case}-hd{self.h_over_d:g}-s{self.safety:g}-{self.coupling}-{self.drag}"
                f"-{self.kernel}")

    def changes(self):
        """What differs from the baseline, in words ('baseline' when nothing)."""
        out = [f"{k}={getattr(self, k):g}" if isinstance(getattr(self, k), float)
               else getattr(self, k) for k in BASELINE if getattr(self, k) != BASELINE[k]]
        return ", ".join(out) or "baseline"


def default_sweep():
    """The default sweep: one-at-a-time variations around the baseline (h/d = 3, safety 1,
    two-way, explicit drag, Wendland C2), plus an h/d sweep of the baseline and of each model
    variant whose error may depend on the resolution (29 points). Measured: 81.5 min on a
    2-core machine shared with other work (about one core free); roughly 17-25 min when idle,
    scaled from the points that ran free. The porous block at h/d = 1.5 and 2 takes the most."""
    points = []

    def add(case, hd, **kw):
        p = Point(case, float(hd), **kw)
        if p not in points:
            points.append(p)

    # single particle: the error comes from the grain's reaction on the fluid (two-way) and
    # from the fluid resolution; the kernel and the coupling are swept in h/d
    for hd in (6, 4, 3, 2.5, 2):
        add("sps", hd)
    for hd in (6, 3, 2):
        add("sps", hd, coupling="oneWay")
        add("sps", hd, kernel="cubicSpline")
    for hd in (6, 3):
        add("sps", hd, drag="semiImplicit")
    for s in (0.5, 1.5, 2.0):
        add("sps", 3, safety=s)
    # porous block (eps = 0.8): the error falls as the fluid is refined (the reference sweep:
    # 12 % at h/d = 6, 3.6 % at h/d = 2)
    for hd in (6, 4, 3, 2, 1.5):
        add("block", hd)
    for hd in (6, 3):
        add("block", hd, coupling="oneWay")
        add("block", hd, kernel="cubicSpline")
    add("block", 3, drag="semiImplicit")     # refused for a rigid block: recorded as skipped
    for s in (0.5, 1.5, 2.0):
        add("block", 3, safety=s)
    return points


def quick_sweep():
    """A smoke sweep (well under a minute): the two cases at h/d = 6 with a short endTime (the
    comparisons then see 1.3 relaxation times after the release, or the last quarter of the
    run), one-way once, and the skipped semi-implicit block."""
    return [Point("sps", 6.0, end_time=0.004),
            Point("sps", 6.0, coupling="oneWay", end_time=0.004),
            Point("block", 6.0, end_time=0.004),
            Point("block", 6.0, drag="semiImplicit", end_time=0.004)]


# ---- running one point ---------------------------------------------------------------------------

class Tools:
    """Paths of the case tools: the compiled ones from a bin directory (like RunFunctions:
    $SPHDEM_BIN, then <repo>/build/bin), sphdemPost from <repo>/utilities."""

    def __init__(self, bin_dir):
        self.bin = Path(bin_dir)
        self.seed = self._find(self.bin, "sphdemSeed")
        self.run = self._find(self.bin, "sphdemRun")
        self.dictionary = self._find(self.bin, "sphdemDictionary")
        self.post = self._find(REPO / "utilities", "sphdemPost")

    @staticmethod
    def _find(folder, name):
        path = folder / name
        if not (path.is_file() and os.access(path, os.X_OK)):
            raise StudyError(f"cannot find {name} in {folder} (build the project, set "
                             f"SPHDEM_BIN or use -bin)")
        return str(path)


class ToolFailed(Exception):
    """A tool returned a non-zero exit status for a point."""

    def __init__(self, tool, code, log):
        super().__init__(f"{tool} exit {code}")
        self.tool, self.code, self.log = tool, code, log

    def last_line(self):
        """The last non-empty line of the tool's log that says something (for the CSV note)."""
        try:
            lines = [ln.strip() for ln in Path(self.log).read_text(errors="replace").splitlines()]
        except OSError:
            return ""
        for line in reversed(lines):
            if line and not set(line) <= set("-=*/\\ "):
                return line.replace("--> ", "")
        return ""


class Runner:
    """Prepares, runs and evaluates the points in a work directory."""

    def __init__(self, tools, work, threads, keep_times):
        self.tools = tools
        self.work = Path(work)
        self.threads = threads
        self.keep_times = keep_times
        self.env = dict(os.environ, OMP_NUM_THREADS=str(threads), SPHDEM_BIN=str(tools.bin))

    # dictionary access through sphdemDictionary
    def get(self, case, file, entry):
        proc = subprocess.run([self.tools.dictionary, "-case", str(case), file, "-entry", entry,
                               "-json"], capture_output=True, text=True, env=self.env)
        if proc.returncode != 0:
            return None
        return json.loads(proc.stdout)

    def set(self, case, file, entry, value):
        self.tool(case, self.tools.dictionary, "sphdemDictionary",
                  [file, "-entry", entry, "-set", str(value)], log_name="log.sphdemDictionary",
                  append=True)

    def tool(self, case, exe, name, args=(), log_name=None, append=False):
        """Run a tool on the case with its output in log.<name>; (wall time, CPU time) in
        seconds, the CPU time being user + system of the process and its threads.
        ToolFailed on a non-zero exit status."""
        log = Path(case) / (log_name or f"log.{name}")
        with open(log, "a" if append else "w") as out:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            code = subprocess.run([exe, "-case", str(case), *args], stdout=out,
                                  stderr=subprocess.STDOUT, env=self.env).returncode
            wall = time.perf_counter() - start
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if code != 0:
            raise ToolFailed(name, code, log)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        return wall, cpu

    def skip_reason(self, point):
        """Why the solver would refuse the point (None if it would not)."""
        src = REPO / "cases" / point.case_dir
        if point.drag == "semiImplicit" and self.get(src, "constant/grainProperties",
                                                     "motion") == "rigid":
            return ("semi-implicit drag is refused for a rigid block (grainProperties motion "
                    "rigid): not run")
        return None

    def prepare(self, point, case):
        """Copy the case's constant/ and system/ to ``case`` and set the point's parameters."""
        src = REPO / "cases" / point.case_dir
        if case.exists():
            shutil.rmtree(case)
        case.mkdir(parents=True)
        for sub in ("constant", "system"):
            shutil.copytree(src / sub, case / sub)
        diameter = as_number(self.get(case, "constant/grainProperties", "diameter"))
        h_factor = as_number(self.get(case, "system/sphSchemes", "hFactor") or 1.5)
        if diameter is None:
            raise StudyError(f"{src}: constant/grainProperties has no diameter")
        self.set(case, "system/seedDict", "fluid/spacing",
                 f"{point.h_over_d * diameter / h_factor:.10g}")
        self.set(case, "system/sphSchemes", "timeStep/safety", f"{point.safety:g}")
        self.set(case, "system/sphSchemes", "kernel", point.kernel)
        self.set(case, "constant/physicsProperties", "drag/implicit",
                 "true" if point.drag == "semiImplicit" else "false")
        if point.coupling == "oneWay":
            effects = self.get(case, "constant/physicsProperties", "effects")
            if not isinstance(effects, list) or "twoWay" not in effects:
                raise StudyError(f"{src}: constant/physicsProperties effects {effects!r} does "
                                 f"not list twoWay")
            effects = [e for e in effects if e != "twoWay"]
            self.set(case, "constant/physicsProperties", "effects", f"({' '.join(effects)})")
        if point.end_time is not None:
            self.set(case, "system/controlDict", "endTime", f"{point.end_time:g}")

    def run(self, point):
        """Run one point; its CSV row (a dict)."""
        case = self.work / point.id
        row = dict(case=point.case_dir, h_over_d=point.h_over_d, safety=point.safety,
                   coupling=point.coupling, drag=point.drag, kernel=point.kernel, error="",
                   wall_s="", steps="", threads=self.threads, status="", workdir=str(case),
                   error_signed="", cpu_s="", note="")
        reason = self.skip_reason(point)
        if reason:
            row.update(status="skipped", workdir="", note=reason)
            return row
        try:
            self.prepare(point, case)
            self.tool(case, self.tools.seed, "sphdemSeed")
            row["wall_s"], row["cpu_s"] = self.tool(case, self.tools.run, "sphdemRun")
            row["steps"] = count_steps(case / "log.sphdemRun")
            early = stopped_early(case / "log.sphdemRun",
                                  as_number(self.get(case, "system/controlDict", "endTime")))
            if early:
                # a signal makes sphdemRun write the state and exit 0: not a complete point
                row.update(status="failed: sphdemRun stopped early", note=early, wall_s="",
                           cpu_s="")
                return row
            self.tool(case, self.tools.post, "sphdemPost", ["-noCheck"])
        except StudyError as err:
            row.update(status="failed: set-up", note=str(err))
            return row
        except ToolFailed as err:
            row.update(status=f"failed: {err}", note=err.last_line())
            if err.tool == "sphdemRun":
                row["wall_s"] = ""          # a run that stopped early has no comparable time
                row["steps"] = count_steps(case / "log.sphdemRun")
            return row
        error, signed, note = read_error(case)
        row.update(error=error, error_signed=signed, note=note,
                   status="ok" if error is not None else "failed: no summary.json")
        if not self.keep_times:
            remove_time_directories(case)
        return row


def as_number(value):
    """A number from a dictionary value read as JSON (a dimensioned value is a list ending in
    the number)."""
    if isinstance(value, list) and value:
        value = value[-1]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return None


def count_steps(log):
    """The step count of sphdemRun's closing 'End: N steps' line ('' when absent)."""
    try:
        text = Path(log).read_text(errors="replace")
    except OSError:
        return ""
    found = re.findall(r"^End: (\d+) steps", text, re.MULTILINE)
    return int(found[-1]) if found else ""


def stopped_early(log, end_time):
    """Why sphdemRun ended before endTime although it exited 0 (a signal: it writes the state
    and stops), or None when it reached endTime."""
    try:
        text = Path(log).read_text(errors="replace")
    except OSError:
        return "no log.sphdemRun"
    signal = re.search(r"^Signal (\d+) received", text, re.MULTILINE)
    end = re.findall(r"^End: \d+ steps, t = ([-+0-9.eE]+)", text, re.MULTILINE)
    if signal:
        return (f"signal {signal.group(1)} received at t = {end[-1] if end else '?'} s "
                f"(stopped from outside: the run wrote its state and ended)")
    if not end:
        return "no 'End:' line in log.sphdemRun"
    if end_time is not None and float(end[-1]) < end_time * (1 - 1e-6):
        return f"ended at t = {end[-1]} s, before endTime {end_time:g} s"
    return None


def read_error(case):
    """(error, signed error or '', note) from the comparison's summary.json."""
    for path in sorted(Path(case).glob("postProcessing/*/*/summary.json")):
        info = json.loads(path.read_text())
        if info.get("type") == "sedimentation":
            return float(info["errorAfter"]), "", f"max over t > t_d, u_t = {info['u_t']:.4g} m/s"
        if info.get("type") == "porousBlock":
            v, v_th = abs(info["v"]), abs(info["v_theory"])
            return (abs(float(info["error"])), (v - v_th) / v_th,
                    f"v/u_t = {v / info['u_t']:.4g}, theory {v_th / info['u_t']:.4g}")
    return None, "", "no sedimentation or porousBlock summary.json in postProcessing/"


def remove_time_directories(case):
    """Remove the result time directories (keep the start time, logs, postProcessing/)."""
    for d in Path(case).iterdir():
        if d.is_dir() and re.fullmatch(r"-?[0-9.eE+-]+", d.name):
            try:
                if float(d.name) == 0:
                    continue
            except ValueError:
                continue
            shutil.rmtree(d)


# ---- the CSV, the table and the figure -----------------------------------------------------------

def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: fmt_csv(r.get(k, "")) for k in CSV_COLUMNS})


def fmt_csv(x):
    if isinstance(x, float):
        return f"{x:.6g}"
    return x


def read_csv(path):
    rows = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            for k in ("h_over_d", "safety", "error", "wall_s", "error_signed", "cpu_s"):
                r[k] = float(r[k]) if r.get(k) not in (None, "") else ""
            for k in ("steps", "threads"):
                r[k] = int(r[k]) if r.get(k) not in (None, "") else ""
            rows.append(r)
    return rows


def case_key(row):
    for key, (directory, _) in CASES.items():
        if row["case"] == directory:
            return key
    return row["case"]


def measured(rows, key):
    """The rows of a case that have an error and a wall time."""
    return [r for r in rows if case_key(r) == key and r["status"] == "ok"
            and r["error"] != "" and r["wall_s"] != "" and r["error"] > 0]


#: Below this CPU time / (wall time x threads) of sphdemRun, a point counts as having shared
#: the cores with other work (an idle machine gives about 0.95 with 2 threads here).
SHARED_USE = 0.75


def cpu_use(row):
    """CPU time / (wall time x threads) of the point's sphdemRun, or None."""
    if row.get("cpu_s") in (None, "") or not row.get("wall_s") or not row.get("threads"):
        return None
    return row["cpu_s"] / (row["wall_s"] * row["threads"])


def shared(row):
    use = cpu_use(row)
    return use is not None and use < SHARED_USE


def pareto_front(rows):
    """The rows no other row beats in both wall time and error, by increasing wall time."""
    front, best = [], math.inf
    for r in sorted(rows, key=lambda r: (r["wall_s"], r["error"])):
        if r["error"] < best:
            front.append(r)
            best = r["error"]
    return front


def variant(row):
    """What differs from the baseline, as a short label (the h/d apart)."""
    parts = []
    if float(row["safety"]) != BASELINE["safety"]:
        parts.append(f"safety {float(row['safety']):g}")
    if row["coupling"] != BASELINE["coupling"]:
        parts.append(row["coupling"])
    if row["drag"] != BASELINE["drag"]:
        parts.append(row["drag"])
    if row["kernel"] != BASELINE["kernel"]:
        parts.append(row["kernel"])
    return ", ".join(parts) or "baseline"


def cheapest_within(rows, tolerance):
    """The row of least wall time with an error within tolerance (None if none)."""
    inside = [r for r in rows if r["error"] <= tolerance]
    return min(inside, key=lambda r: r["wall_s"]) if inside else None


def table(rows):
    """The result table as text lines; '*' marks a point of its case's Pareto front."""
    on_front = {id(r) for key in CASES for r in pareto_front(measured(rows, key))}
    head = (f"{'case':<6} {'h/d':>4} {'safety':>6} {'coupling':<8} {'drag':<12} "
            f"{'kernel':<11} {'error':>8} {'signed':>8} {'wall s':>8} {'steps':>6} {'thr':>3}"
            f" {'cpu':>4}  status")
    lines = [head, "-" * len(head)]
    for r in rows:
        err = f"{100 * r['error']:.3g} %" if r["error"] != "" else "-"
        signed = f"{100 * r['error_signed']:+.3g} %" if r["error_signed"] != "" else ""
        wall = f"{r['wall_s']:.1f}" if r["wall_s"] != "" else "-"
        mark = "*" if id(r) in on_front else " "
        use = f"{cpu_use(r):.2f}" if cpu_use(r) is not None else ""
        status = r["status"] + (f" ({r['note']})" if r["status"] != "ok" and r["note"] else "")
        lines.append(f"{case_key(r):<6} {float(r['h_over_d']):>4g} {float(r['safety']):>6g} "
                     f"{r['coupling']:<8} {r['drag']:<12} {r['kernel']:<11} {err:>8} "
                     f"{signed:>8} {wall:>8} {str(r['steps']):>6} {str(r['threads']):>3}"
                     f" {use:>4} {mark}{status}")
    lines.append("(* = on the Pareto front of its case: no other point is both faster and more "
                 "accurate; signed = too fast (+) / too slow (-), porous block only; cpu = "
                 f"CPU time / (wall time x threads) of sphdemRun: below {SHARED_USE:g} the "
                 "cores were shared with other work and the wall time is inflated)")
    n_shared = sum(shared(r) for r in rows)
    if n_shared:
        lines.append(f"{n_shared} of {len(rows)} points ran on shared cores (cpu < "
                     f"{SHARED_USE:g}): their wall times are not those of an idle machine")
    for key in CASES:
        ok = measured(rows, key)
        if not ok:
            continue
        for tol in (0.01, 0.05):
            best = cheapest_within(ok, tol)
            what = (f"h/d = {float(best['h_over_d']):g} ({variant(best)}), error "
                    f"{100 * best['error']:.3g} % in {best['wall_s']:.1f} s" if best
                    else "no point of the sweep")
            lines.append(f"{key}: cheapest point within {100 * tol:g} %: {what}")
    return lines


def plot(rows, path):
    """Error against sphdemRun wall time, log-log: one marker per case, one colour per variant,
    the Pareto front of each case as a step line with its points circled and labelled."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    markers = {"sps": "o", "block": "s"}
    colours = {}
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, ax = plt.subplots(figsize=(11.5, 6.4))
    for key, (_, label) in CASES.items():
        ok = measured(rows, key)
        if not ok:
            continue
        for r in ok:
            v = variant(r)
            if v not in colours:
                colours[v] = palette[len(colours) % len(palette)]
        for v in sorted({variant(r) for r in ok}, key=list(colours).index):
            for busy in (False, True):
                sel = [r for r in ok if variant(r) == v and shared(r) == busy]
                if not sel:
                    continue
                # hollow: the point shared the cores with other work (inflated wall time)
                ax.scatter([r["wall_s"] for r in sel], [100 * r["error"] for r in sel],
                           marker=markers.get(key, "^"), s=42, alpha=0.9, zorder=3,
                           facecolors="none" if busy else colours[v], edgecolors=colours[v],
                           linewidths=1.3)
        front = pareto_front(ok)
        xs = [r["wall_s"] for r in front]
        ys = [100 * r["error"] for r in front]
        # the best error reachable within a given time: flat until the next front point
        xs_step = xs + [max(r["wall_s"] for r in ok) * 1.6]
        ys_step = ys + [ys[-1]]
        ax.plot(xs_step, ys_step, drawstyle="steps-post", color="0.25",
                ls="-" if key == "sps" else "--", lw=1.2, zorder=2,
                label=f"{label}: Pareto front")
        ax.scatter(xs, ys, marker=markers.get(key, "^"), s=150, facecolors="none",
                   edgecolors="black", linewidths=1.4, zorder=4)
        for r in front:
            text = f"h/d {float(r['h_over_d']):g}"
            if variant(r) != "baseline":
                text += f", {variant(r)}"
            ax.annotate(text, (r["wall_s"], 100 * r["error"]), textcoords="offset points",
                        xytext=(7, 5), fontsize=7.5, zorder=5)
    for tol in (1, 5):
        ax.axhline(tol, color="0.6", lw=0.8, ls=":", zorder=1)
        ax.annotate(f"{tol} %", (1, tol), xycoords=("axes fraction", "data"), ha="right",
                    va="bottom", fontsize=8, color="0.4")
    # legend: cases by marker, variants by colour
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], marker=markers[k], ls="", color="0.3", label=CASES[k][1])
               for k in CASES if measured(rows, k)]
    handles += [Line2D([], [], marker="o", ls="", color=c, label=v) for v, c in colours.items()]
    if any(shared(r) for r in rows):
        handles.append(Line2D([], [], marker="o", ls="", markerfacecolor="none",
                              markeredgecolor="0.3",
                              label=f"hollow: cores shared (cpu/wall < {SHARED_USE:g})"))
    handles += [h for h in ax.get_legend_handles_labels()[0]]
    ax.legend(handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              borderaxespad=0.0)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("sphdemRun wall time [s]")
    ax.set_ylabel("error against theory [%]")
    threads = sorted({r["threads"] for r in rows if r["threads"] != ""})
    ax.set_title("sphdem: accuracy against time (single particle: max |v - v_th|/u_t after t_d;"
                 f"\nporous block: |v - v_th|/v_th; {', '.join(map(str, threads))} thread(s))",
                 fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def machine():
    """A one-line description of this machine (CPU model and count, OS)."""
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    osname = ""
    try:
        osname = Path("/etc/debian_version").read_text().strip()
        osname = f"Debian {osname}"
    except OSError:
        osname = platform.platform()
    return f"{model or platform.processor()}, {os.cpu_count()} CPUs, {osname}"


def report(rows, out, notes=None):
    """Write accuracy.csv and accuracy.png into ``out`` and print the table; with ``notes``
    (lines on how the rows were made), write the table and the notes to accuracy.txt too."""
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "accuracy.csv", rows)
    lines = table(rows)
    run_total = sum(r["wall_s"] for r in rows if r["wall_s"] != "")
    lines.append(f"sum of the sphdemRun wall times in the table: {run_total:.0f} s")
    lines += notes or []
    print("\n".join(lines))
    if notes is not None:
        (out / "accuracy.txt").write_text("\n".join(lines) + "\n")
    if any(measured(rows, k) for k in CASES):
        plot(rows, out / "accuracy.png")
        print(f"Plot: {out / 'accuracy.png'}")
    print(f"Table: {out / 'accuracy.csv'}")


# ---- command line --------------------------------------------------------------------------------

class Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        sys.exit(1)


def parse_args(argv):
    p = Parser(prog="study.py", description=__doc__.split("\n\n")[0], add_help=False,
               allow_abbrev=False, formatter_class=argparse.RawDescriptionHelpFormatter,
               epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("-help", "--help", "-h", action="help", help="print this help and exit")
    p.add_argument("-quick", "--quick", action="store_true",
                   help="the smoke sweep (4 points at h/d = 6, endTime 4 ms, under a minute); "
                        f"outputs default to {QUICK_WORK}/ instead of this directory")
    p.add_argument("-cases", "--cases", metavar="LIST",
                   help=f"comma-separated cases to run, among {', '.join(CASES)} (default: all)")
    p.add_argument("-points", "--points", metavar="PATTERNS",
                   help="comma-separated shell patterns on the point ids (see -list), e.g. "
                        "'sps-hd6-*,*cubicSpline'")
    p.add_argument("-list", "--list", action="store_true",
                   help="list the points of the sweep (after the filters) and exit")
    p.add_argument("-endTime", "--endTime", type=float, metavar="T",
                   help="override every point's endTime (a shortened sweep)")
    p.add_argument("-threads", "--threads", type=int, default=len(os.sched_getaffinity(0)),
                   metavar="N", help="OMP_NUM_THREADS of the runs (default: all cores, "
                                     "%(default)s here)")
    p.add_argument("-work", "--work", type=Path, metavar="DIR",
                   help=f"work directory, one sub-directory per point (default: {DEFAULT_WORK},"
                        f" {QUICK_WORK} with -quick)")
    p.add_argument("-out", "--out", type=Path, metavar="DIR",
                   help=f"where accuracy.csv/.png/.txt go (default: {HERE}; with -quick the "
                        "work directory)")
    p.add_argument("-bin", "--bin", type=Path, metavar="DIR",
                   help="directory of sphdemSeed, sphdemRun, sphdemDictionary (default: "
                        "$SPHDEM_BIN, else <repo>/build/bin)")
    p.add_argument("-keepTimes", "--keepTimes", action="store_true",
                   help="keep each point's time directories (default: removed after "
                        "sphdemPost; logs, dictionaries and postProcessing/ stay)")
    p.add_argument("-update", "--update", action="store_true",
                   help="run the selected points and replace their rows in -out's accuracy.csv "
                        "(the other rows stay; e.g. to re-run points that failed)")
    p.add_argument("-plotOnly", "--plotOnly", action="store_true",
                   help="run nothing: redraw the figure and the table from -out's accuracy.csv")
    return p.parse_args(argv)


def select(points, args):
    if args.cases:
        wanted = [c.strip() for c in args.cases.split(",") if c.strip()]
        for c in wanted:
            if c not in CASES:
                raise StudyError(f"-cases: unknown case '{c}' (have {', '.join(CASES)})")
        points = [p for p in points if p.case in wanted]
    if args.points:
        patterns = [s.strip() for s in args.points.split(",") if s.strip()]
        points = [p for p in points if any(fnmatch.fnmatchcase(p.id, pat) for pat in patterns)]
    if args.endTime is not None:
        points = [replace(p, end_time=args.endTime) for p in points]
    if not points:
        raise StudyError("no point left after -cases/-points")
    return points


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    work = (args.work or (QUICK_WORK if args.quick else DEFAULT_WORK)).resolve()
    out = (args.out or (work if args.quick else HERE)).resolve()
    if args.plotOnly:
        if not (out / "accuracy.csv").is_file():
            raise StudyError(f"{out / 'accuracy.csv'}: missing (run the sweep first)")
        report(read_csv(out / "accuracy.csv"), out, old_notes_of(out) or None)
        return 0
    points = select(quick_sweep() if args.quick else default_sweep(), args)
    if args.list:
        for p in points:
            extra = f", endTime {p.end_time:g}" if p.end_time is not None else ""
            print(f"{p.id:<48} {p.changes()}{extra}")
        print(f"{len(points)} points")
        return 0
    cases_dir = (REPO / "cases").resolve()
    if work == cases_dir or cases_dir in work.parents:
        raise StudyError(f"-work {work}: must not be inside {cases_dir}")
    if args.threads < 1:
        raise StudyError("-threads must be at least 1")
    bin_dir = args.bin or os.environ.get("SPHDEM_BIN") or REPO / "build" / "bin"
    runner = Runner(Tools(bin_dir), work, args.threads, args.keepTimes)
    work.mkdir(parents=True, exist_ok=True)

    previous, old_notes = [], []
    if args.update:
        if not (out / "accuracy.csv").is_file():
            raise StudyError(f"-update: {out / 'accuracy.csv'} missing (run the sweep first)")
        previous = read_csv(out / "accuracy.csv")
        old_notes = old_notes_of(out)
    started = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    print(f"study.py: {len(points)} points, {args.threads} thread(s), work {work}, out {out}")
    rows = []
    t0 = time.perf_counter()
    for i, point in enumerate(points, 1):
        clock = datetime.datetime.now(datetime.timezone.utc).strftime("%H:%M:%S")
        print(f"[{i}/{len(points)} {clock}] {point.id} ...", end=" ", flush=True)
        row = runner.run(point)
        rows.append(row)
        if row["status"] == "ok":
            print(f"error {100 * row['error']:.3g} %, {row['wall_s']:.1f} s, "
                  f"{row['steps']} steps", flush=True)
        else:
            print(f"{row['status']}: {row['note']}", flush=True)
        out.mkdir(parents=True, exist_ok=True)
        # partial results survive an interruption
        write_csv(out / "accuracy.csv", merge(previous, rows) if args.update else rows)
    total = time.perf_counter() - t0
    print()
    what = (f"{total:.0f} s ({total / 60:.1f} min) wall time (copy, seed, run, post), started "
            f"{started}, {args.threads} thread(s), on {machine()}")
    if args.update:
        notes = old_notes + [f"updated: re-ran {', '.join(p.id for p in points)} in {what}"]
        rows = merge(previous, rows)
    else:
        notes = [f"sweep of {len(points)} points: {what}"]
    report(rows, out, notes)
    return 3 if any(r["status"].startswith("failed") for r in rows) else 0


def old_notes_of(out):
    """The lines of an existing accuracy.txt that say how its rows were made."""
    if not (out / "accuracy.txt").is_file():
        return []
    return [ln for ln in (out / "accuracy.txt").read_text().splitlines()
            if ln.startswith(("sweep of", "updated:", "total wall time", "started"))]


def row_key(row):
    """What identifies a point in the CSV."""
    return (row["case"], float(row["h_over_d"]), float(row["safety"]), row["coupling"],
            row["drag"], row["kernel"])


def merge(previous, rows):
    """``previous`` with the rows of the same points replaced by ``rows``; new points last."""
    new = {row_key(r): r for r in rows}
    merged = [new.pop(row_key(r), r) for r in previous]
    return merged + [r for r in rows if row_key(r) in new]


if __name__ == "__main__":
    try:
        sys.exit(main())
    except StudyError as err:
        print(f"study.py: error: {err}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        sys.exit(130)
