"""Fixed-step co-simulation master for :class:`cosim.blocks.Block` instances.

Usage::

    m = Master()
    m.add(Step(time=0.1, final=2e5, unit="Pa"), "ref")
    m.add(controller, "pid")
    m.add(plant_fmu, "plant")
    m.connect("ref.y", "pid.r")
    m.connect("plant.p_end", "pid.y")
    m.connect("pid.u", "plant.valve")
    df = m.run(stop_time=2.0, step_size=1e-3)

Step semantics
--------------
The master has one fixed communication step ``h`` (s) and communication points
``t_k = k*h``, k = 0 .. N, ``N = stop_time/h``.  Each block has a period of
``m_b = sample_time/h`` steps (1 when ``sample_time`` is None); it is *hit* at
the points where ``k % m_b == 0`` and its outputs are held (zero-order hold)
in between.  Before the run every block is ``reset()``, and every
non-feedthrough block's ``initial_outputs()`` become its outputs at ``t_0``.

At every communication point ``t_k`` the master

0. makes visible, for every non-feedthrough block hit at ``t_k``, the outputs
   its previous ``step`` returned (the values valid at ``t_k``);
1. calls the hit blocks in the *execution order*: the source blocks (no
   inputs) first, then a topological order of the dependency graph, ties
   broken by the order the blocks were added.  The graph has an edge
   A -> B when an output of a direct-feedthrough block A feeds B; outputs of
   non-feedthrough blocks (FMUs, UnitDelay) are already known at ``t_k`` and
   create no edge.  A cycle in this graph is an algebraic loop and is
   rejected (:class:`AlgebraicLoopError`) before the run.  Each call gets the
   current value of every input; a direct-feedthrough block's result is its
   output at ``t_k`` for the blocks after it; a non-feedthrough block's result
   is its output at its next hit ``t_k + T_b`` and stays hidden until then.
   A non-feedthrough block is not stepped when ``t_k + T_b > stop_time``
   (its result would never be used, and an FMU would be advanced past the
   stop time);
2. records the outputs of all blocks as valid at ``t_k``.

Variables named in :meth:`Master.record` are read with ``block.variables()``
at each hit of their block, just before its ``step`` (for an FMU: its state at
``t_k``), and held in between.
"""

from __future__ import annotations

import csv
import difflib
import heapq
import math
import os
import sys
import tempfile
import time as _time
from os import PathLike
from typing import Callable, Iterable, TextIO

import numpy as np
import pandas as pd

from .blocks import Block, check_outputs

__all__ = ["Master", "AlgebraicLoopError", "SimulationError", "write_csv", "read_csv"]


class AlgebraicLoopError(ValueError):
    """A cycle made only of direct-feedthrough blocks.

    Attributes:
        blocks: names of the blocks of the cycle, in signal-flow order.
        signals: the connections of the cycle as ``("src.out", "dst.in")`` pairs.
    """

    def __init__(self, blocks: list[str], signals: list[tuple[str, str]]):
        self.blocks = blocks
        self.signals = signals
        path = ", ".join(f"{s} -> {d}" for s, d in signals)
        super().__init__(
            f"algebraic loop through the direct-feedthrough blocks {blocks}: {path}; "
            "break it with a UnitDelay or a block with direct_feedthrough=False"
        )


class SimulationError(RuntimeError):
    """A block failed during :meth:`Master.run`.

    Attributes:
        block: name of the failing block (None if not attributable).
        time: communication point t_k (s) at which it failed.
        trace: DataFrame of the communication points fully recorded before
            ``time`` (same layout as the result of a successful run).
    The original exception is ``__cause__``.
    """

    def __init__(self, message: str, block: str | None, time: float, trace: pd.DataFrame):
        super().__init__(message)
        self.block = block
        self.time = time
        self.trace = trace


def _split(ref: str, what: str) -> tuple[str, str]:
    if not isinstance(ref, str) or "." not in ref:
        raise ValueError(f"{what} {ref!r} must be of the form 'block.signal'")
    block, signal = ref.split(".", 1)
    if not block or not signal:
        raise ValueError(f"{what} {ref!r} must be of the form 'block.signal'")
    return block, signal


def _suggest(name: str, choices: Iterable[str]) -> str:
    choices = list(choices)
    close = difflib.get_close_matches(name, choices, n=3)
    if close:
        return f"; did you mean {close}?"
    return f"; available: {choices}"


class _ProgressBar:
    """Text progress bar on a stream, redrawn at most 10 times per second."""

    def __init__(self, stop_time: float, stream: TextIO | None = None, width: int = 30):
        self.stop_time, self.width = stop_time, width
        self.stream = stream if stream is not None else sys.stderr
        self.start = _time.monotonic()
        self.shown = False

    def __call__(self, t: float, stop_time: float) -> None:
        self.shown = True
        frac = min(1.0, t / stop_time) if stop_time > 0 else 1.0
        n = int(round(frac * self.width))
        elapsed = _time.monotonic() - self.start
        self.stream.write(
            f"\r[{'#' * n}{'.' * (self.width - n)}] {frac * 100:5.1f}% "
            f"t = {t:.4g}/{stop_time:.4g} s, {elapsed:.1f} s elapsed"
        )
        if frac >= 1.0:
            self.stream.write("\n")
        self.stream.flush()


class Master:
    """Fixed-step co-simulation master (see the module docstring for the semantics)."""

    progress_min_steps: int = 20_000
    """With ``progress=True`` the bar is shown only when stop_time/h exceeds this."""

    def __init__(self) -> None:
        self._blocks: dict[str, Block] = {}
        self._inputs_of: dict[tuple[str, str], tuple[str, str]] = {}  # (dst, in) -> (src, out)
        self._record: dict[str, list[str]] = {}  # block -> extra variables

    # -- building ------------------------------------------------------------
    @property
    def blocks(self) -> dict[str, Block]:
        """The blocks by name, in the order they were added (a copy)."""
        return dict(self._blocks)

    @property
    def connections(self) -> list[tuple[str, str]]:
        """Connections as ``("src.out", "dst.in")`` pairs, in the order they were made."""
        return [(f"{s}.{o}", f"{d}.{i}") for (d, i), (s, o) in self._inputs_of.items()]

    def add(self, block: Block, name: str | None = None) -> Block:
        """Add ``block`` under ``name`` (default: ``block.name``); returns the block."""
        if not isinstance(block, Block):
            raise TypeError(f"add(): expected a cosim.blocks.Block, got {type(block).__name__}")
        if name is None:
            name = getattr(block, "name", None)
            if name is None:
                raise ValueError(f"add(): no name given for {block!r}")
        if not isinstance(name, str) or not name or "." in name:
            raise ValueError(f"block name {name!r} must be a non-empty string without '.'")
        if name in self._blocks:
            raise ValueError(f"a block named {name!r} already exists")
        if any(b is block for b in self._blocks.values()):
            other = next(n for n, b in self._blocks.items() if b is block)
            raise ValueError(f"block {name!r} is the same object as block {other!r}")
        for what, names in (("input", block.input_names), ("output", block.output_names)):
            dup = sorted({n for n in names if names.count(n) > 1})
            if dup:
                raise ValueError(f"block {name!r}: duplicate {what} name(s) {dup}")
        self._blocks[name] = block
        return block

    def _block(self, name: str) -> Block:
        try:
            return self._blocks[name]
        except KeyError:
            raise KeyError(f"no block named {name!r}{_suggest(name, self._blocks)}") from None

    def connect(self, src: str, dst: str) -> None:
        """Feed output ``src`` ("block.output") to input ``dst`` ("block.input")."""
        sb, so = _split(src, "source")
        db, di = _split(dst, "destination")
        sblock, dblock = self._block(sb), self._block(db)
        if so not in sblock.output_names:
            raise ValueError(f"block {sb!r} has no output {so!r}{_suggest(so, sblock.output_names)}")
        if di not in dblock.input_names:
            raise ValueError(f"block {db!r} has no input {di!r}{_suggest(di, dblock.input_names)}")
        if (db, di) in self._inputs_of:
            s, o = self._inputs_of[(db, di)]
            raise ValueError(f"input {dst} is already connected to {s}.{o}")
        self._inputs_of[(db, di)] = (sb, so)

    def record(self, names: str | Iterable[str]) -> None:
        """Also record the internal variables ``names`` ("block.variable", e.g. FMU locals).

        They are read with ``block.variables([...])`` at every hit of the block,
        just before its step, and checked when the run starts.
        """
        if isinstance(names, str):
            names = [names]
        for ref in names:
            b, v = _split(ref, "recorded variable")
            self._block(b)
            lst = self._record.setdefault(b, [])
            if v not in lst:
                lst.append(v)

    def terminate(self) -> None:
        """Call ``terminate()`` on every block (frees FMU instances)."""
        for b in self._blocks.values():
            b.terminate()

    # -- planning --------------------------------------------------------------
    def _check_unconnected(self) -> None:
        missing = [f"{n}.{i}" for n, b in self._blocks.items() for i in b.input_names
                   if (n, i) not in self._inputs_of]
        if missing:
            raise ValueError(f"unconnected input(s): {', '.join(missing)}")

    def execution_order(self) -> list[str]:
        """Block names in the order they are called within a communication step.

        Raises AlgebraicLoopError for a cycle of direct-feedthrough blocks.
        """
        names = list(self._blocks)
        index = {n: k for k, n in enumerate(names)}
        succ: dict[str, set[str]] = {n: set() for n in names}
        indeg = {n: 0 for n in names}
        for (d, _i), (s, _o) in self._inputs_of.items():
            if self._blocks[s].direct_feedthrough and d not in succ[s]:
                succ[s].add(d)
                indeg[d] += 1

        def key(n: str) -> tuple[int, int]:
            return (0 if not self._blocks[n].inputs else 1, index[n])

        ready = [key(n) for n in names if indeg[n] == 0]
        heapq.heapify(ready)
        order: list[str] = []
        while ready:
            n = names[heapq.heappop(ready)[1]]
            order.append(n)
            for d in succ[n]:
                indeg[d] -= 1
                if indeg[d] == 0:
                    heapq.heappush(ready, key(d))
        if len(order) < len(names):
            left = {n for n in names if n not in order}
            raise self._loop_error(left, index)
        return order

    def _loop_error(self, left: set[str], index: dict[str, int]) -> AlgebraicLoopError:
        """Extract one cycle from the blocks ``left`` over by the topological sort."""
        preds: dict[str, list[tuple[str, str, str]]] = {n: [] for n in left}
        for (d, i), (s, o) in self._inputs_of.items():
            if d in left and s in left and self._blocks[s].direct_feedthrough:
                preds[d].append((s, o, i))
        # every node left has a predecessor left: walk back until a node repeats
        n = min(left, key=index.get)
        seen: list[str] = []
        while n not in seen:
            seen.append(n)
            n = min(preds[n], key=lambda p: index[p[0]])[0]
        cycle = seen[seen.index(n):][::-1]  # signal-flow order
        signals = []
        for k, d in enumerate(cycle):
            s = cycle[k - 1]
            _, o, i = min((p for p in preds[d] if p[0] == s), key=lambda p: (p[1], p[2]))
            signals.append((f"{s}.{o}", f"{d}.{i}"))
        # start with the first block of the cycle in signal-flow order
        blocks = [s.split(".", 1)[0] for s, _ in signals]
        return AlgebraicLoopError(blocks, signals)

    def _periods(self, h: float) -> list[int]:
        periods = []
        for name, b in self._blocks.items():
            T = b.sample_time
            if T is None:
                periods.append(1)
                continue
            try:
                Tf = float(T)
            except (TypeError, ValueError):
                Tf = math.nan
            m = round(Tf / h) if math.isfinite(Tf) and Tf > 0 else 0
            if m < 1 or abs(m * h - Tf) > 1e-9 * max(Tf, h):
                raise ValueError(
                    f"block {name!r}: sample time {T!r} s is not a positive integer multiple "
                    f"of the communication step h = {h!r} s"
                )
            periods.append(m)
        return periods

    # -- running -------------------------------------------------------------
    def run(self, stop_time: float, step_size: float = 1e-3,
            progress: bool | Callable[[float, float], None] = True) -> pd.DataFrame:
        """Simulate from t = 0 to ``stop_time`` (s) with communication step ``step_size`` (s).

        Args:
            stop_time: end time in s, an integer multiple of ``step_size``.
            step_size: communication step h in s.
            progress: True: text bar on stderr when stop_time/h exceeds
                ``progress_min_steps``; False: none; a callable: called as
                ``progress(t, stop_time)`` at most 10 times per second and at the end.

        Returns:
            DataFrame indexed by time (s, index name "time") with one column
            "block.output" per output of every block, then the recorded
            variables; ``df.attrs["units"]`` maps column names to units.

        Raises:
            ValueError: unconnected inputs, bad sample times or stop time,
                unknown recorded variables (before the run starts).
            AlgebraicLoopError: a loop of direct-feedthrough blocks.
            SimulationError: a block raised during the run; carries ``trace``.
        """
        h = float(step_size)
        if not (math.isfinite(h) and h > 0):
            raise ValueError(f"step_size must be a positive number of seconds, got {step_size!r}")
        stop_time = float(stop_time)
        N = round(stop_time / h) if math.isfinite(stop_time) and stop_time >= 0 else -1
        if N < 0 or abs(N * h - stop_time) > 1e-9 * max(stop_time, h):
            raise ValueError(f"stop_time {stop_time!r} s is not a non-negative integer multiple of step_size {h!r} s")
        if not self._blocks:
            raise ValueError("no blocks to simulate")
        self._check_unconnected()
        order_names = self.execution_order()
        periods = self._periods(h)

        names = list(self._blocks)
        blocks = [self._blocks[n] for n in names]
        idx = {n: k for k, n in enumerate(names)}
        order = [idx[n] for n in order_names]
        ft = [bool(b.direct_feedthrough) for b in blocks]
        nonft = [i for i in range(len(blocks)) if not ft[i]]
        wiring = [[(inp, idx[self._inputs_of[(n, inp)][0]], self._inputs_of[(n, inp)][1])
                   for inp in blocks[i].input_names] for i, n in enumerate(names)]
        extras = [list(self._record.get(n, ())) for n in names]

        # columns
        columns, units, col_src = [], {}, []  # col_src: (is_extra, block index, key)
        for i, (n, b) in enumerate(zip(names, blocks)):
            for p in b.outputs:
                columns.append(f"{n}.{p.name}")
                units[columns[-1]] = p.unit
                col_src.append((False, i, p.name))
            seen_out = set(b.output_names)
            extra_units = b.variable_units(extras[i]) if extras[i] else {}
            for v in list(extras[i]):
                if v in seen_out:  # already recorded as an output
                    extras[i].remove(v)
                    continue
                columns.append(f"{n}.{v}")
                units[columns[-1]] = extra_units.get(v, "")
                col_src.append((True, i, v))

        data = np.full((N + 1, len(columns)), np.nan)
        times = np.arange(N + 1) * h

        def trace(rows: int) -> pd.DataFrame:
            df = pd.DataFrame(data[:rows].copy(), index=pd.Index(times[:rows], name="time"), columns=columns)
            df.attrs["units"] = dict(units)
            return df

        report = None
        if callable(progress):
            report = progress
        elif progress and N > self.progress_min_steps:
            report = _ProgressBar(stop_time)

        current: list[dict] = [{} for _ in blocks]
        pending: list[dict | None] = [None] * len(blocks)
        held_extras: list[dict] = [{} for _ in blocks]
        out_keys = [set(b.output_names) for b in blocks]
        k, t, active = 0, 0.0, 0
        try:
            for i in range(len(blocks)):
                active = i
                blocks[i].reset()
            for i in nonft:
                active = i
                current[i] = check_outputs(blocks[i], names[i], blocks[i].initial_outputs())
        except Exception as e:
            raise SimulationError(
                f"block {names[active]!r} failed before the run: {type(e).__name__}: {e}",
                names[active], 0.0, trace(0)) from e
        for i in range(len(blocks)):  # check the recorded names before the run
            if extras[i]:
                try:
                    blocks[i].variables(extras[i])
                except Exception as e:
                    raise ValueError(f"cannot record {extras[i]} of block {names[i]!r}: {e}") from e

        last_report = _time.monotonic()
        try:
            for k in range(N + 1):
                t = k * h
                active = None
                for i in nonft:
                    if k % periods[i] == 0 and pending[i] is not None:
                        current[i] = pending[i]
                        pending[i] = None
                for i in order:
                    m = periods[i]
                    if k % m:
                        continue
                    active = i
                    b = blocks[i]
                    if extras[i]:
                        held_extras[i] = b.variables(extras[i])
                    if not ft[i] and k + m > N:
                        continue
                    u = {inp: current[s][o] for inp, s, o in wiring[i]}
                    out = b.step(t, u)
                    if type(out) is not dict or out.keys() != out_keys[i]:
                        out = dict(check_outputs(b, names[i], out))
                    if ft[i]:
                        current[i] = out
                    else:
                        pending[i] = out
                row = data[k]
                for j, (is_extra, i, key) in enumerate(col_src):
                    active = i
                    row[j] = held_extras[i][key] if is_extra else current[i][key]
                if report is not None and (k & 63) == 0:
                    now = _time.monotonic()
                    if now - last_report >= 0.1:
                        last_report = now
                        report(t, stop_time)
        except Exception as e:
            if isinstance(report, _ProgressBar) and report.shown:
                report.stream.write("\n")
            who = names[active] if active is not None else None
            where = f"block {who!r}" if who is not None else "the master"
            raise SimulationError(
                f"{where} failed at t = {t:.9g} s: {type(e).__name__}: {e}", who, t, trace(k)
            ) from e
        if report is not None:
            report(stop_time, stop_time)
        return trace(N + 1)


# ---------------------------------------------------------------------------
# CSV with units
# ---------------------------------------------------------------------------


def write_csv(df: pd.DataFrame, path: str | PathLike) -> None:
    """Write a run result to ``path`` as CSV with a units row, atomically.

    Layout: line 1 is the header (index name, default "time", then the column
    names), line 2 the units (``s`` for time, then ``df.attrs["units"]`` per
    column, empty when unknown), then one row per communication point with
    full float precision.  Read it back with :func:`read_csv`.

    The file is written to a temporary file in the same directory and renamed
    over ``path`` only when complete, so an interrupted or failed write never
    leaves a partial file (an existing ``path`` stays untouched).
    """
    path = os.fspath(path)
    units = df.attrs.get("units", {})
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp", dir=directory)
    try:
        try:  # mkstemp makes the file 0600: keep the mode of the file replaced, else 0644
            mode = os.stat(path).st_mode & 0o7777
        except OSError:
            mode = 0o644
        os.chmod(tmp, mode)
        with os.fdopen(fd, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow([df.index.name or "time", *map(str, df.columns)])
            w.writerow(["s", *(units.get(c, "") for c in df.columns)])
            df.to_csv(f, header=False, lineterminator="\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def read_csv(path: str | PathLike) -> pd.DataFrame:
    """Read a file written by :func:`write_csv`; units go to ``df.attrs["units"]``."""
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        unit_row = next(r)
    df = pd.read_csv(path, skiprows=[1], index_col=0)
    df.index.name = header[0]
    df.attrs["units"] = dict(zip(header[1:], unit_row[1:]))
    return df
