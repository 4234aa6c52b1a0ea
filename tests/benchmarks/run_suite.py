#!/usr/bin/python3
"""run_suite.py: sphdem side by side with the installed peer codes, in one invocation, one table.

Workloads (tests/benchmarks/README.md says how each configuration matches its peer):
  dambreak  3D dam break of peers/in.sph_dambreak_liggghts at dx = 0.03, 0.02, 0.013 m (25k, 85k,
            300k fluid): sphdem matching the peer's numerics (bench_dambreak mode=match, the density
            integrated trapezoidally with its rate from the force pass; and mode=match
            density=endOfStep, a continuity pass of its own as LIGGGHTS's) and with its own
            defaults (mode=default); LIGGGHTS on 1 and 2 MPI ranks; PySPH 1.0b1
            (pysph.examples.dam_break_3d --openmp) on 1 and 2 threads.
  settle    grain settling of peers/in.dem_lammps at 10k (25x25x16) and 50k (50x50x20) grains:
            settle phase, then the measured phase on the settled bed; sphdem (bench_settle, the
            settle phase run once on 2 threads and saved, then 1 and 2 threads from that state);
            LAMMPS GRANULAR (lmp) and LIGGGHTS (peers/in.dem_liggghts) on 1 and 2 ranks.
  coupled   the porous block of cases/constantPorosityBlock at eps = 0.8, h/d = 2 (no peer):
            seeded with sphdemSeed into a scratch copy, run by bench_coupled on 1 and 2 threads.

Every configuration runs in its own process (peak memory: VmHWM of the sphdem process,
/usr/bin/time 'maximum resident set size' of each peer process, summed over MPI ranks). The codes
of one size run one after the other, so that a ratio compares runs made minutes apart on the same
machine. A peer that is not installed gets rows saying so, and the suite goes on.

Usage:
  tests/benchmarks/run_suite.py --build-dir BUILD            # the full suite (about 15-20 min on 2 cores)
  tests/benchmarks/run_suite.py --build-dir BUILD --quick    # smallest sizes, few steps (< 2 min)
Options: --parts dambreak,settle,coupled  --dx 0.03,0.02  --grains 10k,50k (or NXxNYxNZ)
         --peers liggghts,lammps,pysph|none  --out FILE  --work DIR  --keep-work  --no-build
         --note TEXT (added to the header)
Output: the table on stdout and in --out (default tests/benchmarks/results/suite-<date>.txt, or
suite-quick-<date>.txt with --quick), and every command with its output in the .log beside it.
Exit status: 0 when every run succeeded (peers not installed do not count), 3 when some run
failed, 1 on a usage error.
"""

import argparse
import contextlib
import ctypes
import datetime
import io
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
PY = "/usr/bin/python3"

# Step counts: full suite and --quick. (steps, for sphdem / LIGGGHTS / PySPH)
DAMBREAK_STEPS = {0.03: (150, 150, 60), 0.02: (80, 80, 30), 0.013: (40, 40, 20)}
DAMBREAK_STEPS_QUICK = {0.03: (20, 20, 5)}
DAMBREAK_CODES = (("sphdem match", ["mode=match"]), ("sphdem match endOfStep", ["mode=match", "density=endOfStep"]),
                  ("sphdem default", ["mode=default"]))
SETTLE_SIZES = {"10k": (25, 25, 16), "50k": (50, 50, 20)}
SETTLE_STEPS = {"10k": (3000, 2000), "50k": (3000, 2000)}  # (nsettle, nrun): the input's defaults
SETTLE_STEPS_QUICK = {"10k": (500, 200)}
COUPLED_STEPS, COUPLED_STEPS_QUICK = 60, 8
RUN_TIMEOUT = 1200  # seconds per process


class Suite:
    def __init__(self, args):
        self.a = args
        self.rows = []  # dicts
        self.failures = 0
        self.log = None
        self.work = None
        self.mode = None  # None, "record" or "replay" (run_part)
        self.cache = {}  # command -> (rc, out, wall): the runs of run_part's first pass and rounds
        self.pending = []

    def scaled(self, n):
        """A measured step count times --scale (at least 5)."""
        return max(5, int(round(n * self.a.scale)))

    # ---- processes -------------------------------------------------------------------------
    def run(self, cmd, env=None, cwd=None, label="", measure=False):
        """Run a command (list, or str for the shell), log it, return (rc, stdout+stderr, wall).
        measure: a measured configuration. With --repeat N a part runs in three passes (see
        run_part): its measured configurations are first only recorded, then run in N rounds, each
        round every configuration once in turn, and the part's code then reads the fastest
        successful run of each (by wall time: setup is the same each time)."""
        key = (repr(cmd), repr(sorted((env or {}).items())), cwd)
        if self.mode == "record":
            if measure:
                if key not in self.cache and all(k != key for k, *_ in self.pending):
                    self.pending.append((key, cmd, env, cwd, label))
                return 0, "", 0.0
            r = self.run_once(cmd, env, cwd, label)
            self.cache[key] = r
            return r
        if self.mode == "replay" and key in self.cache:
            return self.cache[key]
        return self.run_once(cmd, env, cwd, label)

    def run_part(self, name):
        """Run part `name`. With --repeat N > 1, interleaved: a first pass of the part's code runs
        what is not measured (builds, settle phases, seeding) and records the measured commands;
        then N rounds run each measured command once, in the part's order; a second pass of the
        part's code takes each command's fastest successful run (or, where none succeeded, its first
        failure). A slow
        spell of a shared host then falls on every configuration of a round alike, instead of on
        the N runs of one configuration, which biased the ratios between them."""
        fn = getattr(self, name)
        if self.a.repeat <= 1:
            fn()
            return
        rows0, fail0 = len(self.rows), self.failures
        self.mode, self.pending = "record", []
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # (the second pass prints the part)
                fn()
        finally:
            self.mode = None
        del self.rows[rows0:]
        self.failures = fail0
        print(f"\n== {name}: {len(self.pending)} measured configurations, {self.a.repeat} rounds", flush=True)
        for i in range(self.a.repeat):
            for key, cmd, env, cwd, label in self.pending:
                r = self.run_once(cmd, env, cwd, f"{label} (round {i + 1}/{self.a.repeat})")
                best = self.cache.get(key)
                if best is None or (r[0] == 0 and (best[0] != 0 or r[2] < best[2])):
                    self.cache[key] = r
        self.mode = "replay"
        try:
            fn()
        finally:
            self.mode = None

    def run_once(self, cmd, env=None, cwd=None, label=""):
        e = dict(os.environ)
        if env:
            e.update(env)
        shown = cmd if isinstance(cmd, str) else " ".join(cmd)
        envs = " ".join(f"{k}={v}" for k, v in (env or {}).items())
        self.logw(f"\n$ {('(cd ' + cwd + ') ') if cwd else ''}{envs + ' ' if envs else ''}{shown}\n")
        t0 = time.perf_counter()
        try:
            p = subprocess.run(cmd, env=e, cwd=cwd, shell=isinstance(cmd, str), stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, timeout=RUN_TIMEOUT)
            rc, out = p.returncode, p.stdout
        except subprocess.TimeoutExpired as x:
            rc, out = 124, (x.stdout or b"").decode() if isinstance(x.stdout, bytes) else (x.stdout or "")
        wall = time.perf_counter() - t0
        self.logw(out if len(out) < 20000 else out[:4000] + "\n[... cut ...]\n" + out[-12000:])
        self.logw(f"[rc {rc}, {wall:.1f} s{(' ' + label) if label else ''}]\n")
        if rc != 0:
            print(f"  !! {label or shown}: exit {rc}; see the log", file=sys.stderr, flush=True)
        return rc, out, wall

    def logw(self, text):
        if self.log:
            self.log.write(text)
            self.log.flush()

    def bench(self, name):
        return os.path.join(self.a.build_dir, "tests", "benchmarks", name)

    @staticmethod
    def result(out):
        """The key=value pairs of the last RESULT line."""
        d = None
        for line in out.splitlines():
            if line.startswith("RESULT "):
                d = dict(kv.split("=", 1) for kv in line.split()[1:])
        return d

    def add(self, **kw):
        self.rows.append(kw)
        if self.mode == "record":  # (run_part's first pass: its rows are dropped)
            return
        if kw.get("status", "ok") == "ok":
            print(f"  {kw['part']:9s} {kw['size']:>8s} {kw['code']:>22s} {kw['threads']}t  "
                  f"{kw['psteps'] / 1e6:8.3f} M particle-steps/s  ({kw['seconds']:.2f} s)", flush=True)
        else:
            print(f"  {kw['part']:9s} {kw['size']:>8s} {kw['code']:>22s} {kw['threads']}t  {kw['status']}", flush=True)

    def fail_row(self, part, size, code, threads, status):
        if not status.startswith(("not installed", "skipped", "input not found")):
            self.failures += 1
        self.add(part=part, size=size, code=code, threads=threads, status=status)

    def peer_on(self, name):
        return self.a.peers == "all" or name in self.a.peers.split(",")

    def peer_input(self, name):
        p = os.path.join(self.a.peers_dir, name)
        return p if os.path.isfile(p) else None

    # ---- machine -----------------------------------------------------------------------------
    @staticmethod
    def cpu_busy(seconds=1.0):
        """Fraction of all CPUs busy over a short window (from /proc/stat)."""
        def snap():
            with open("/proc/stat") as f:
                v = [int(x) for x in f.readline().split()[1:]]
            return sum(v), v[3] + v[4]
        try:
            t0, i0 = snap()
            time.sleep(seconds)
            t1, i1 = snap()
            return 1.0 - (i1 - i0) / max(1, t1 - t0)
        except OSError:
            return float("nan")

    @staticmethod
    def other_busy_processes():
        """Processes of others using CPU now (not this suite's own tree)."""
        mine = {os.getpid()}
        out = []
        try:
            ps = subprocess.run(["ps", "-eo", "pid,ppid,pcpu,args", "--sort=-pcpu"], stdout=subprocess.PIPE,
                                text=True).stdout.splitlines()[1:]
        except OSError:
            return out
        for line in ps:
            f = line.split(None, 3)
            if len(f) < 4:
                continue
            pid, ppid, pcpu, args = int(f[0]), int(f[1]), float(f[2]), f[3]
            if pid in mine or ppid in mine or args.startswith("ps "):
                continue
            if pcpu >= 20.0:
                out.append(f"{pid} {pcpu:.0f}% {args[:60]}")
        return out

    def machine(self):
        lines = []
        try:
            ls = subprocess.run(["lscpu"], stdout=subprocess.PIPE, text=True).stdout
            get = lambda k: (re.search(rf"^{k}:\s*(.+)$", ls, re.M) or [None, "?"])[1].strip()
            model, ncpu, sockets = get("Model name"), get(r"CPU\(s\)"), get(r"Socket\(s\)")
            cores, tpc, l3 = get(r"Core\(s\) per socket"), get(r"Thread\(s\) per core"), get("L3 cache")
            lines.append(f"CPU: {model}, {ncpu} CPUs ({sockets} socket(s) x {cores} cores x {tpc} thread(s))"
                         + (f", L3 {l3}" if l3 != "?" else ""))
        except OSError:
            lines.append("CPU: lscpu not available")
        try:
            with open("/proc/meminfo") as f:
                mt = int(re.search(r"MemTotal:\s+(\d+)", f.read()).group(1))
            lines.append(f"Memory: {mt / 1048576:.1f} GiB")
        except (OSError, AttributeError):
            pass
        osname = "?"
        try:
            with open("/etc/os-release") as f:
                osname = re.search(r'^PRETTY_NAME="?([^"\n]+)', f.read(), re.M).group(1)
        except (OSError, AttributeError):
            pass
        lines.append(f"OS: {osname}, kernel {os.uname().release}")
        comp = "?"
        cache = os.path.join(self.a.build_dir, "CMakeCache.txt")
        try:
            with open(cache) as f:
                c = f.read()
            cxx = re.search(r"^CMAKE_CXX_COMPILER:FILEPATH=(.+)$", c, re.M).group(1)
            bt = re.search(r"^CMAKE_BUILD_TYPE:STRING=(.*)$", c, re.M).group(1)
            ver = subprocess.run([cxx, "--version"], stdout=subprocess.PIPE, text=True).stdout.splitlines()[0]
            comp = f"{ver} ({cxx}), CMAKE_BUILD_TYPE={bt}"
        except (OSError, AttributeError, IndexError):
            pass
        lines.append(f"Compiler: {comp}")
        try:
            lib = ctypes.CDLL(os.path.join(self.a.build_dir, "capi", "libsphdem.so"))
            lib.sphdem_build_info.restype = ctypes.c_char_p
            lib.sphdem_version_string.restype = ctypes.c_char_p
            lines.append(f"sphdem {lib.sphdem_version_string().decode()}: {lib.sphdem_build_info().decode()}")
        except OSError as x:
            lines.append(f"sphdem: cannot load libsphdem.so ({x})")
        return lines

    def peer_versions(self):
        v = []
        lig, lmp, mpi = shutil.which("liggghts"), shutil.which("lmp"), shutil.which("mpirun")
        v.append(f"LIGGGHTS: {lig or 'not installed'}" + (f" ({self.liggghts_version})" if lig and self.liggghts_version else ""))
        v.append(f"LAMMPS: {lmp or 'not installed'}" + (f" ({self.lammps_version})" if lmp and self.lammps_version else ""))
        v.append(f"mpirun: {mpi or 'not installed'}")
        v.append(f"PySPH: {self.pysph_version or 'not installed'}")
        return v

    # ---- part 1: dam break ---------------------------------------------------------------------
    def dambreak(self):
        steps_of = DAMBREAK_STEPS_QUICK if self.a.quick else DAMBREAK_STEPS
        inp = self.peer_input("in.sph_dambreak_liggghts")
        for dx in self.a.dx:
            s_sph, s_lig, s_py = (self.scaled(n) for n in steps_of.get(dx, (max(10, int(40 * (0.013 / dx) ** 3)),) * 2 + (15,)))
            size = f"dx={dx:g}"
            print(f"\n== dam break, {size}", flush=True)
            # match: densityIntegration trapezoidal (one pair pass a step); match endOfStep: the
            # continuity pass of its own before the pressure, in the order of LIGGGHTS's
            # sph/density/continuity (two pair passes a step, as LIGGGHTS)
            for code, args in DAMBREAK_CODES:
                for th in (1, 2):
                    rc, out, _ = self.run([self.bench("bench_dambreak"), f"dx={dx}", f"steps={s_sph}", f"threads={th}"]
                                          + args + ["warmup=3"], env={"OMP_NUM_THREADS": str(th)},
                                          label=f"{code} dx={dx} {th}t", measure=True)
                    r = self.result(out)
                    if rc != 0 or not r:
                        self.fail_row("dambreak", size, code, th, f"failed (exit {rc})")
                        continue
                    self.add(part="dambreak", size=size, dx=dx, code=code, threads=th, steps=int(r["steps"]),
                             seconds=float(r["seconds"]), particles=int(r["fluid"]), walls=int(r["walls"]),
                             psteps=float(r["psteps"]), neigh=float(r["neigh"]), pairs=float(r["pairs"]),
                             kib=float(r["kib_per_particle"]), peak_kib=int(r["peak_kib"]),
                             dt=float(r["dt_mean"]), stages=r.get("stages", ""), status="ok")
            # LIGGGHTS
            for ranks in (1, 2):
                code = "LIGGGHTS"
                if not self.peer_on("liggghts"):
                    self.fail_row("dambreak", size, code, ranks, "skipped (--peers)")
                    continue
                if not shutil.which("liggghts") or (ranks == 2 and not shutil.which("mpirun")):
                    self.fail_row("dambreak", size, code, ranks,
                                  "not installed" if not shutil.which("liggghts") else "not installed (mpirun)")
                    continue
                if not inp:
                    self.fail_row("dambreak", size, code, ranks, "input not found (in.sph_dambreak_liggghts)")
                    continue
                self.peer_lammps_like("dambreak", size, code, ranks, "liggghts", inp,
                                      ["-var", "dx", str(dx), "-var", "nsteps", str(s_lig)],
                                      ["-var", "pgrid", "1 2 1"] if ranks == 2 else [], dx=dx)
            # PySPH
            for th in (1, 2):
                code = "PySPH (2 evals/step)"
                if not self.peer_on("pysph"):
                    self.fail_row("dambreak", size, code, th, "skipped (--peers)")
                    continue
                if not self.pysph_version:
                    self.fail_row("dambreak", size, code, th, "not installed")
                    continue
                d = os.path.join(self.work, f"pysph_dx{dx}_{th}t")
                rss = os.path.join(self.work, f"pysph_dx{dx}_{th}t.rss")
                rc, out, _ = self.run(["/usr/bin/time", "-f", "%M", "-o", rss, PY, "-m", "pysph.examples.dam_break_3d",
                                       "--dx", str(dx), "--max-steps", str(s_py), "--disable-output", "--openmp", "-d", d],
                                      env={"OMP_NUM_THREADS": str(th)}, label=f"PySPH dx={dx} {th}t", measure=True)
                m_f = re.search(r"^\s*fluid:\s*(\d+)", out, re.M)
                m_t = re.search(r"^\s*Total:\s*(\d+)", out, re.M)
                m_r = re.search(r"Run took:\s*([0-9.eE+-]+)", out)
                if rc != 0 or not (m_f and m_r):
                    self.fail_row("dambreak", size, code, th, f"failed (exit {rc})")
                    continue
                nf, sec = int(m_f.group(1)), float(m_r.group(1))
                peak = self.read_rss([rss])
                self.add(part="dambreak", size=size, dx=dx, code=code, threads=th, steps=s_py, seconds=sec,
                         particles=nf, walls=int(m_t.group(1)) - nf if m_t else 0, psteps=nf * s_py / sec,
                         neigh=None, pairs=None, kib=peak / nf if peak else None, peak_kib=peak, dt=None,
                         stages="", status="ok")

    @staticmethod
    def read_rss(files):
        tot = 0
        for f in files:
            try:
                with open(f) as fh:
                    vals = [int(x) for x in fh.read().split() if x.isdigit()]
                tot += vals[-1]
            except (OSError, IndexError, ValueError):
                return None
        return tot

    def peer_lammps_like(self, part, size, code, ranks, exe, inp, vars_, extra, dx=None):
        """Run LIGGGHTS or LAMMPS on 1 rank (plain) or 2 (mpirun --bind-to core); parse the last run."""
        tag = f"{exe}_{part}_{size}_{ranks}r".replace("=", "")
        rssbase = os.path.join(self.work, tag + ".rss")
        # (stale files removed before the runs; with run_part's rounds the files read are the last
        # round's: a peak RSS, the same from run to run, where the time is the fastest round's)
        for f in (rssbase + ".0", rssbase + ".1"):
            if os.path.exists(f) and self.mode != "replay":
                os.remove(f)
        args = [exe, "-in", inp, "-echo", "none", "-log", os.path.join(self.work, tag + ".lammpslog")] + vars_ + extra
        if ranks == 1:
            cmd = ["/usr/bin/time", "-f", "%M", "-o", rssbase + ".0"] + args
        else:
            q = " ".join("'" + a.replace("'", "'\\''") + "'" for a in args)
            cmd = ["mpirun", "--allow-run-as-root", "--bind-to", "core", "-np", str(ranks), "sh", "-c",
                   f'exec /usr/bin/time -f %M -o {rssbase}.$OMPI_COMM_WORLD_RANK {q}']
        rc, out, _ = self.run(cmd, env={"OMP_NUM_THREADS": "1"}, label=f"{code} {size} {ranks} rank(s)", measure=True)
        loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", out)
        if rc != 0 or not loops:
            self.fail_row(part, size, code, ranks, f"failed (exit {rc})")
            return
        sec, procs, steps, atoms = float(loops[-1][0]), int(loops[-1][1]), int(loops[-1][2]), int(loops[-1][3])
        tn = re.findall(r"Total # of neighbors = (\d+)", out)
        nneigh = int(tn[-1]) if tn else None
        if part == "dambreak":
            created = [int(x) for x in re.findall(r"Created (\d+) atoms", out)]
            nf = created[0] if created else atoms
            walls = atoms - nf
        else:
            nf, walls = atoms, 0
        peak = self.read_rss([f"{rssbase}.{r}" for r in range(ranks)])
        ps = nf * steps / sec
        # kinetic energy at the start and the end of the last (measured) run
        ke0 = ke1 = None
        blocks = re.split(r"\n\s*Step\s+Atoms\s+KinEng\s+CPU\s*\n", out)
        if len(blocks) > 1:
            rowsk = re.findall(r"^\s*\d+\s+\d+\s+([0-9.eE+-]+)\s+[0-9.eE+-]+\s*$", blocks[-1].split("Loop time")[0], re.M)
            if rowsk:
                ke0, ke1 = float(rowsk[0]), float(rowsk[-1])
        self.add(part=part, size=size, dx=dx, code=code, threads=ranks, steps=steps, seconds=sec, particles=nf,
                 walls=walls, psteps=ps, neigh=(nneigh / nf) if nneigh is not None else None,
                 pairs=(nneigh * steps / sec) if nneigh is not None else None,
                 kib=peak / nf if peak else None, peak_kib=peak, dt=None, stages="", ke0=ke0, ke1=ke1, status="ok")

    # ---- part 2: grain settling ------------------------------------------------------------------
    def settle(self):
        steps_of = SETTLE_STEPS_QUICK if self.a.quick else SETTLE_STEPS
        inp_lmp, inp_lig = self.peer_input("in.dem_lammps"), self.peer_input("in.dem_liggghts")
        for g in self.a.grains:
            nx, ny, nz = SETTLE_SIZES[g] if g in SETTLE_SIZES else tuple(int(v) for v in g.split("x"))
            nsettle, nrun = steps_of.get(g, (500, 200) if self.a.quick else (3000, 2000))
            nrun = self.scaled(nrun)
            size = f"{nx * ny * nz // 1000}k" if g in SETTLE_SIZES else g
            print(f"\n== grain settling, {nx}x{ny}x{nz} = {nx * ny * nz} grains, settle {nsettle} + measure {nrun} steps",
                  flush=True)
            ck = os.path.join(self.work, f"settled_{nx}x{ny}x{nz}.h5")
            st = str(self.a.settle_threads)
            rc, out, _ = self.run([self.bench("bench_settle"), f"nx={nx}", f"ny={ny}", f"nz={nz}", f"nsettle={nsettle}",
                                   f"threads={st}", f"save={ck}"], env={"OMP_NUM_THREADS": st},
                                  label=f"sphdem settle phase {size}")
            r = self.result(out)
            if rc != 0 or not r:
                for th in (1, 2):
                    self.fail_row("settle", size, "sphdem", th, f"settle phase failed (exit {rc})")
            else:
                self.settle_info = getattr(self, "settle_info", {})
                self.settle_info[size] = r
                for th in (1, 2):
                    rc, out, _ = self.run([self.bench("bench_settle"), f"nx={nx}", f"ny={ny}", f"nz={nz}", f"nrun={nrun}",
                                           f"threads={th}", f"load={ck}", "warmup=20"], env={"OMP_NUM_THREADS": str(th)},
                                          label=f"sphdem settled bed {size} {th}t", measure=True)
                    r = self.result(out)
                    if rc != 0 or not r:
                        self.fail_row("settle", size, "sphdem", th, f"failed (exit {rc})")
                        continue
                    ng = int(r["grains"])
                    self.add(part="settle", size=size, code="sphdem", threads=th, steps=int(r["steps"]),
                             seconds=float(r["seconds"]), particles=ng, walls=0, psteps=float(r["psteps"]),
                             neigh=float(r["neigh"]), pairs=float(r["pairs"]), kib=float(r["kib_per_particle"]),
                             peak_kib=int(r["peak_kib"]), dt=1e-4, stages=r.get("stages", ""),
                             ke0=float(r["ke_start"]), ke1=float(r["ke_end"]), status="ok")
            vars_ = ["-var", "nx", str(nx), "-var", "ny", str(ny), "-var", "nz", str(nz), "-var", "nsettle", str(nsettle),
                     "-var", "nrun", str(nrun)]
            for exe, code, inp, key in (("lmp", "LAMMPS", inp_lmp, "lammps"), ("liggghts", "LIGGGHTS", inp_lig, "liggghts")):
                for ranks in (1, 2):
                    if not self.peer_on(key):
                        self.fail_row("settle", size, code, ranks, "skipped (--peers)")
                        continue
                    if not shutil.which(exe) or (ranks == 2 and not shutil.which("mpirun")):
                        self.fail_row("settle", size, code, ranks,
                                      "not installed" if not shutil.which(exe) else "not installed (mpirun)")
                        continue
                    if not inp:
                        self.fail_row("settle", size, code, ranks, "input not found")
                        continue
                    self.peer_lammps_like("settle", size, code, ranks, exe, inp, vars_, [])

    # ---- part 3: coupled porous block --------------------------------------------------------------
    def coupled(self):
        steps = self.scaled(COUPLED_STEPS_QUICK if self.a.quick else COUPLED_STEPS)
        print(f"\n== coupled porous block, eps = 0.8, h/d = 2, {steps} steps", flush=True)
        src = os.path.join(ROOT, "cases", "constantPorosityBlock")
        case = os.path.join(self.work, "porousBlock_eps0.8_hd2")
        size = "eps0.8"
        if self.mode != "replay":  # (run_part's second pass reads the runs made on this case)
            shutil.rmtree(case, ignore_errors=True)
            os.makedirs(case)
            for d in ("constant", "system"):
                shutil.copytree(os.path.join(src, d), os.path.join(case, d))
        bindir = os.path.join(self.a.build_dir, "bin")
        dic = os.path.join(bindir, "sphdemDictionary")
        ok = True
        # h/d = 2 with h = 1.5 x spacing and d = 1e-4 m: spacing = 2e-4/1.5 = 0.004/30
        for f, k, v in (("system/seedDict", "fluid/spacing", repr(2 * 1e-4 / 1.5)),
                        ("system/seedDict", "fluid/regions/block/porosity", "0.8"),
                        ("system/seedDict", "grains/regions/block/porosity", "0.8"),
                        ("constant/physicsProperties", "coupling/nominalPorosity", "0.8"),
                        ("system/controlDict", "functions/block/porosity", "0.8")):
            rc, _, _ = self.run([dic, "-case", case, f, "-entry", k, "-set", v], label="sphdemDictionary")
            ok = ok and rc == 0
        rc, out, _ = self.run([os.path.join(bindir, "sphdemSeed"), "-case", case], label="sphdemSeed")
        if not ok or rc != 0:
            for th in (1, 2):
                self.fail_row("coupled", size, "sphdem", th, f"seeding failed (exit {rc})")
            return
        for th in (1, 2):
            rc, out, _ = self.run([self.bench("bench_coupled"), f"case={case}", f"steps={steps}", "warmup=3",
                                   f"threads={th}"], env={"OMP_NUM_THREADS": str(th)}, label=f"sphdem coupled {th}t",
                                  measure=True)
            r = self.result(out)
            if rc != 0 or not r:
                self.fail_row("coupled", size, "sphdem", th, f"failed (exit {rc})")
                continue
            self.add(part="coupled", size=size, code="sphdem", threads=th, steps=int(r["steps"]),
                     seconds=float(r["seconds"]), particles=int(r["fluid"]) + int(r["grains"]),
                     fluid=int(r["fluid"]), grains=int(r["grains"]), walls=int(r["walls"]), psteps=float(r["psteps"]),
                     neigh=float(r["neigh"]), pairs=float(r["pairs"]), kib=float(r["kib_per_particle"]),
                     peak_kib=int(r["peak_kib"]), dt=float(r["dt_mean"]), stages=r.get("stages", ""), status="ok")

    # ---- the table -----------------------------------------------------------------------------------
    def find(self, part, size, code, threads):
        for r in self.rows:
            if r["part"] == part and r["size"] == size and r["code"] == code and r["threads"] == threads \
                    and r.get("status") == "ok":
                return r
        return None

    @staticmethod
    def f(v, fmt="{:.3g}", none="n/a"):
        return none if v is None else fmt.format(v)

    def table(self, header):
        L = list(header)
        parts = [("dambreak", "1. Dam break (in.sph_dambreak_liggghts): fluid particle-steps/s"),
                 ("settle", "2. Grain settling (in.dem_lammps), measured phase on the settled bed: grain-steps/s"),
                 ("coupled", "3. Coupled porous block (cases/constantPorosityBlock, eps 0.8, h/d 2), no peer: "
                             "(fluid + grain)-steps/s")]
        for part, title in parts:
            rows = [r for r in self.rows if r["part"] == part]
            if not rows:
                continue
            L += ["", title, ""]
            L.append(f"{'size':>9s} {'code / config':>22s} {'thr':>3s} {'particles':>9s} {'steps':>5s} {'wall s':>7s} "
                     f"{'Mp-steps/s':>10s} {'neigh/p':>7s} {'Mpairs/s':>9s} {'KiB/p':>6s} {'x 2thr':>6s} "
                     f"{'vs peer (same thr)':>30s}")
            for r in rows:
                if r.get("status") != "ok":
                    L.append(f"{r['size']:>9s} {r['code']:>22s} {r['threads']:>3d}   {r['status']}")
                    continue
                one = self.find(part, r["size"], r["code"], 1)
                sp = (r["psteps"] / one["psteps"]) if (one and r["threads"] == 2) else None
                vs = ""
                if r["code"].startswith("sphdem") and part != "coupled":
                    peers = ("LIGGGHTS", "PySPH (2 evals/step)") if part == "dambreak" else ("LAMMPS", "LIGGGHTS")
                    bits = []
                    for pcode in peers:
                        pr = self.find(part, r["size"], pcode, r["threads"])
                        if pr:
                            bits.append(f"{r['psteps'] / pr['psteps']:.2f}x {pcode.split()[0]}")
                    vs = ", ".join(bits)
                L.append(f"{r['size']:>9s} {r['code']:>22s} {r['threads']:>3d} {r['particles']:>9d} {r['steps']:>5d} "
                         f"{r['seconds']:>7.2f} {r['psteps'] / 1e6:>10.3f} {self.f(r.get('neigh'), '{:.1f}'):>7s} "
                         f"{self.f(None if r.get('pairs') is None else r['pairs'] / 1e6, '{:.1f}'):>9s} "
                         f"{self.f(r.get('kib'), '{:.3f}'):>6s} {self.f(sp, '{:.2f}', ''):>6s} {vs:>30s}")
            # growth of the cost per particle-step, smallest to largest size
            sizes = []
            for r in rows:
                if r["size"] not in sizes:
                    sizes.append(r["size"])
            if len(sizes) > 1:
                L.append("")
                L.append(f"  cost per particle-step, {sizes[0]} -> {sizes[-1]} (growth = rate({sizes[0]}) / "
                         f"rate({sizes[-1]}) - 1):")
                codes = []
                for r in rows:
                    if (r["code"], r["threads"]) not in codes:
                        codes.append((r["code"], r["threads"]))
                for code, th in codes:
                    a, b = self.find(part, sizes[0], code, th), self.find(part, sizes[-1], code, th)
                    if a and b:
                        L.append(f"    {code:>22s} {th}t: {1e9 / a['psteps']:8.1f} ns -> {1e9 / b['psteps']:8.1f} ns  "
                                 f"growth {100 * (a['psteps'] / b['psteps'] - 1):+6.1f} %")
            if part == "dambreak":
                dts = [(r["size"], r["code"], r["dt"]) for r in rows if r.get("status") == "ok" and r.get("dt")
                       and r["threads"] == 1]
                if dts:
                    L.append("")
                    L.append("  sphdem time step (s): " + ", ".join(f"{c.split()[1]} {s} {d:.3g}" for s, c, d in dts))
            if part == "settle":
                kes = []
                for r in rows:
                    if r.get("status") == "ok" and r.get("ke0") is not None and r["threads"] == 1:
                        kes.append(f"{r['code']} {r['size']} {r['ke0'] / r['particles']:.2e} -> "
                                   f"{r['ke1'] / r['particles']:.2e}")
                if kes:
                    L.append("")
                    L.append("  kinetic energy per grain over the measured phase (J), settled-bed check: " + "; ".join(kes))
                for sz, r in sorted(getattr(self, "settle_info", {}).items()):
                    ng, ns, sec = int(r["grains"]), int(r["settle_steps"]), float(r["settle_seconds"])
                    L.append(f"  sphdem settle phase {sz} (run once, {r['threads']} thread(s), saved, loaded by both measured runs): "
                             f"{ns} steps, {sec:.1f} s, {ng * ns / sec / 1e6:.3f} M grain-steps/s, "
                             f"kinetic energy per grain at its end {float(r['ke_settled']) / ng:.2e} J")
            srows = [r for r in rows if r.get("status") == "ok" and r.get("stages")]
            if srows:
                L.append("")
                L.append("  sphdem share of the measured step time by stage (top 6; 'unprofiled' = outside the stage "
                         "timers):")
                for r in srows:
                    st = r["stages"].split(",")[:6]
                    L.append(f"    {r['size']:>8s} {r['code']:>15s} {r['threads']}t: " +
                             ", ".join(s.replace(":", " ") + "%" for s in st))
        L += ["", "Targets (issue 7), from the ratios above:"] + self.targets()
        return L

    def targets(self):
        out = []

        def verdict(ok):
            return "MET" if ok else "NOT MET"
        db_sizes = [s for s in dict.fromkeys(r["size"] for r in self.rows if r["part"] == "dambreak")]

        def db_ratios(code, peer):  # (size, code's 2-thread rate / peer's 2-thread rate) where both ran
            rat = []
            for s in db_sizes:
                a, b = self.find("dambreak", s, code, 2), self.find("dambreak", s, peer, 2)
                if a and b:
                    rat.append((s, a["psteps"] / b["psteps"]))
            return rat
        # 1: sphdem match 2t >= 2x LIGGGHTS 2 ranks at every size
        rat = db_ratios("sphdem match", "LIGGGHTS")
        if rat:
            out.append(f"  dam break, matching config, 2 threads >= 2x LIGGGHTS 2 ranks at every size: "
                       + ", ".join(f"{s} {v:.2f}x" for s, v in rat) + f"  -> {verdict(all(v >= 2 for _, v in rat))}"
                       + " (densityIntegration trapezoidal: one pair pass a step)")
        else:
            out.append("  dam break vs LIGGGHTS 2 ranks: not measured")
        rat = db_ratios("sphdem match endOfStep", "LIGGGHTS")
        if rat:
            out.append(f"    the same with densityIntegration endOfStep (two pair passes a step, as LIGGGHTS): "
                       + ", ".join(f"{s} {v:.2f}x" for s, v in rat))
        rat = db_ratios("sphdem match", "PySPH (2 evals/step)")
        if rat:
            out.append(f"  dam break, matching config, 2 threads >= 10x PySPH 2 threads: "
                       + ", ".join(f"{s} {v:.2f}x" for s, v in rat) + f"  -> {verdict(all(v >= 10 for _, v in rat))}"
                       + " (PySPH's step has 2 force evaluations)")
        else:
            out.append("  dam break vs PySPH 2 threads: not measured")
        a, b = self.find("settle", "50k", "sphdem", 2), self.find("settle", "50k", "LAMMPS", 2)
        if a and b:
            v = a["psteps"] / b["psteps"]
            out.append(f"  grain settling, 2 threads >= 1.5x LAMMPS 2 ranks at 50k: {v:.2f}x  -> {verdict(v >= 1.5)}")
        else:
            out.append("  grain settling vs LAMMPS 2 ranks at 50k: not measured")
        gl = []
        for part, code in (("dambreak", "sphdem match"), ("dambreak", "sphdem match endOfStep"), ("dambreak", "sphdem default"),
                           ("settle", "sphdem")):
            sizes = [s for s in dict.fromkeys(r["size"] for r in self.rows if r["part"] == part)]
            if len(sizes) < 2:
                continue
            for th in (1, 2):
                a, b = self.find(part, sizes[0], code, th), self.find(part, sizes[-1], code, th)
                if a and b:
                    gl.append((f"{code} {th}t {sizes[0]}->{sizes[-1]}", a["psteps"] / b["psteps"] - 1))
        if gl:
            out.append("  cost per particle-step growth < 20 % smallest to largest: "
                       + ", ".join(f"{n} {100 * g:+.1f} %" for n, g in gl) + f"  -> {verdict(all(g < 0.2 for _, g in gl))}")
        else:
            out.append("  cost growth: not measured (needs two sizes)")
        spl = []
        for r in self.rows:
            if r.get("status") == "ok" and r["code"].startswith("sphdem") and r["threads"] == 2:
                one = self.find(r["part"], r["size"], r["code"], 1)
                if one:
                    spl.append((f"{r['part']} {r['size']} {r['code'].replace('sphdem', '').strip() or 'sphdem'}",
                                r["psteps"] / one["psteps"]))
        if spl:
            out.append("  2 threads >= 1.8x one thread: " + ", ".join(f"{n} {v:.2f}x" for n, v in spl)
                       + f"  -> {verdict(all(v >= 1.8 for _, v in spl))}")
        mem = [(r["code"], r["threads"], r["kib"]) for r in self.rows
               if r.get("status") == "ok" and r["part"] == "dambreak" and r["code"].startswith("sphdem")
               and r["particles"] > 250000]
        if mem:
            out.append("  peak memory <= 0.5 KiB per particle at 300k (VmHWM / fluid particles): "
                       + ", ".join(f"{c[len('sphdem '):]} {t}t {k:.3f}" for c, t, k in mem)
                       + f"  -> {verdict(all(k <= 0.5 for _, _, k in mem))}")
        else:
            out.append("  peak memory at 300k: not measured")
        return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--build-dir", default=os.environ.get("SPHDEM_BUILD_DIR", os.path.join(ROOT, "build")),
                    help="cmake build directory of sphdem (Release) [$SPHDEM_BUILD_DIR or ./build]")
    ap.add_argument("--parts", default="dambreak,settle,coupled")
    ap.add_argument("--dx", default=None, help="dam-break spacings, e.g. 0.03,0.02,0.013")
    ap.add_argument("--grains", default=None, help="settling sizes: 10k,50k or NXxNYxNZ")
    ap.add_argument("--peers", default="all", help="all, none, or a list of liggghts,lammps,pysph")
    ap.add_argument("--peers-dir", default=os.path.join(HERE, "peers"), help="the peer inputs [tests/benchmarks/peers]")
    ap.add_argument("--quick", action="store_true", help="smallest sizes, few steps (< 2 min)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--work", default=None, help="scratch directory [a new one under /tmp, removed at the end]")
    ap.add_argument("--keep-work", action="store_true")
    ap.add_argument("--no-build", action="store_true", help="do not build the benchmark programs first")
    ap.add_argument("--note", default="", help="a line added to the header")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run each measured configuration N times and keep the fastest (a shared or virtual "
                         "machine whose speed varies between runs), in N rounds of a part's configurations [1]")
    ap.add_argument("--settle-threads", type=int, default=2, help="threads of sphdem's (unmeasured) settle phase [2]")
    ap.add_argument("--scale", type=float, default=1.0,
                    help="multiply every measured step count (not the settle phase) by this factor [1]")
    a = ap.parse_args()
    a.build_dir = os.path.abspath(a.build_dir)
    a.parts = [p.strip() for p in a.parts.split(",") if p.strip()]
    for p in a.parts:
        if p not in ("dambreak", "settle", "coupled"):
            ap.error(f"unknown part '{p}'")
    a.dx = [float(v) for v in a.dx.split(",")] if a.dx else ([0.03] if a.quick else [0.03, 0.02, 0.013])
    a.grains = a.grains.split(",") if a.grains else (["10k"] if a.quick else ["10k", "50k"])
    for g in a.grains:
        if g not in SETTLE_SIZES and not re.fullmatch(r"\d+x\d+x\d+", g):
            ap.error(f"--grains: '{g}' is neither 10k, 50k nor NXxNYxNZ")
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M")
    if not a.out:
        a.out = os.path.join(HERE, "results", f"suite-{'quick-' if a.quick else ''}{stamp}.txt")
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)

    S = Suite(a)
    logpath = os.path.splitext(a.out)[0] + ".log"
    S.log = open(logpath, "w")
    S.work = os.path.abspath(a.work) if a.work else tempfile.mkdtemp(prefix="sphdem-suite-")
    os.makedirs(S.work, exist_ok=True)
    t_start = time.perf_counter()
    started = datetime.datetime.now(datetime.timezone.utc)

    if not a.no_build:
        rc, _, _ = S.run(["cmake", "--build", a.build_dir, "--target", "bench_dambreak", "bench_settle", "bench_coupled",
                          "-j", "1"], label="build")
        if rc != 0:
            print("building the benchmark programs failed; see " + logpath, file=sys.stderr)
            return 1
    for b in ("bench_dambreak", "bench_settle", "bench_coupled"):
        if not os.access(S.bench(b), os.X_OK):
            print(f"{S.bench(b)} not found: build the 'benchmarks' target of {a.build_dir}", file=sys.stderr)
            return 1

    # peers: versions (and a warm-up of PySPH's compiled kernels, so compile time is not measured)
    S.liggghts_version = S.lammps_version = S.pysph_version = None
    if shutil.which("liggghts"):
        rc, out, _ = S.run("echo | liggghts -echo none -log none", label="LIGGGHTS version")
        m = re.search(r"LIGGGHTS \(Version ([^)]+)\)", out)
        S.liggghts_version = m.group(1) if m else None
    if shutil.which("lmp"):
        rc, out, _ = S.run("echo | lmp -echo none -log none", label="LAMMPS version")
        m = re.search(r"LAMMPS \(([^)]+)\)", out)
        S.lammps_version = m.group(1) if m else None
    if os.access(PY, os.X_OK):
        rc, out, _ = S.run([PY, "-c", "import pysph; print('PySPH', pysph.__version__)"], label="PySPH version")
        m = re.search(r"PySPH (\S+)", out)
        S.pysph_version = m.group(1) if (rc == 0 and m) else None
    if S.pysph_version and "dambreak" in a.parts and S.peer_on("pysph"):
        S.run([PY, "-m", "pysph.examples.dam_break_3d", "--dx", "0.1", "--max-steps", "2", "--disable-output", "--openmp",
               "-d", os.path.join(S.work, "pysph_warmup")], env={"OMP_NUM_THREADS": "1"}, label="PySPH warm-up (compile cache)")

    busy0 = S.cpu_busy()
    others0 = S.other_busy_processes()
    print(f"sphdem benchmark suite: parts {','.join(a.parts)}; CPU busy before start {100 * busy0:.0f} %", flush=True)
    busy_marks, part_walls = [], []
    for p in a.parts:
        t_part = time.perf_counter()
        S.run_part(p)
        part_walls.append((p, time.perf_counter() - t_part))
        busy_marks.append(S.other_busy_processes())
    wall = time.perf_counter() - t_start
    busy1 = S.cpu_busy()
    others, seen = [], set()
    for x in others0 + [x for m in busy_marks for x in m]:
        if x.split()[0] not in seen:
            seen.add(x.split()[0])
            others.append(x)
    loaded = bool(others) or busy0 > 0.25

    hdr = [f"sphdem benchmark suite ({'--quick' if a.quick else 'full'}), {started.strftime('%Y-%m-%d %H:%M')} UTC",
           f"command: {' '.join([os.path.relpath(sys.argv[0], os.getcwd())] + sys.argv[1:])}",
           f"total wall time: {wall:.0f} s ({wall / 60:.1f} min)"]
    hdr += S.machine() + S.peer_versions()
    db = DAMBREAK_STEPS_QUICK if a.quick else DAMBREAK_STEPS
    se = SETTLE_STEPS_QUICK if a.quick else SETTLE_STEPS
    sc = S.scaled
    st = []
    if "dambreak" in a.parts:
        st.append("dam break (sphdem/LIGGGHTS/PySPH) "
                  + ", ".join(f"dx {k:g}: {'/'.join(str(sc(n)) for n in v)}" for k, v in db.items() if k in a.dx))
    if "settle" in a.parts:
        st.append("settling (settle + measured) "
                  + ", ".join(f"{k}: {v[0]} + {sc(v[1])}" for k, v in se.items() if k in a.grains))
    if "coupled" in a.parts:
        st.append(f"coupled {sc(COUPLED_STEPS_QUICK if a.quick else COUPLED_STEPS)}")
    hdr.append("steps: " + "; ".join(st) + (f" (--scale {a.scale:g})" if a.scale != 1 else ""))
    hdr.append("wall time by part: " + ", ".join(f"{p} {w:.0f} s" for p, w in part_walls))
    hdr.append(f"machine load: CPU busy {100 * busy0:.0f} % before the start (1 s sample), {100 * busy1:.0f} % after; "
               f"other busy processes seen: {'; '.join(others) if others else 'none'}")
    if loaded:
        hdr.append("MEASURED ON A LOADED MACHINE: other processes were using the CPUs; absolute rates are low, "
                   "ratios from the same run less affected")
    if a.repeat > 1:
        hdr.append(f"repeats: each measured configuration ran {a.repeat} times, in {a.repeat} rounds of each part's "
                   f"configurations in turn; the table shows the fastest run of each (--repeat {a.repeat})")
    if a.note:
        hdr.append("note: " + a.note)
    hdr.append("columns: Mp-steps/s = particles x steps / loop time (fluid particles for the dam break, grains for the "
               "settling, fluid + grains for the coupled case); neigh/p = sphdem: mean neighbours within the kernel "
               "support per fluid particle (meanNeighbours), contacts per grain counted from both sides for the "
               "settling; LIGGGHTS/LAMMPS: 'Total # of neighbors' (half list, cutoff + skin) / particles; PySPH: n/a; "
               "Mpairs/s = neigh/p x Mp-steps/s; KiB/p = peak RSS (summed over ranks) / particles; x 2thr = 2-thread "
               "(rank) rate / 1-thread rate; vs peer = sphdem rate / peer rate at the same thread (rank) count")
    lines = S.table(hdr)
    text = "\n".join(lines) + "\n"
    print("\n" + text)
    with open(a.out, "w") as f:
        f.write(text)
    print(f"table: {a.out}\nlog:   {logpath}")
    S.log.close()
    if not a.keep_work and not a.work:
        shutil.rmtree(S.work, ignore_errors=True)
    return 3 if S.failures else 0


if __name__ == "__main__":
    sys.exit(main())
