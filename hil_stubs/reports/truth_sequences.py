"""Random sequences against the plant's truth: a hypothesis state machine on the embedded
simulator, driven through the host driver, with :class:`firmware_model.sim.truth.TruthMonitor`
checking every 1 ms tick.

Rules are host commands (set_depth, set_displacement, open, close, home, stop, disable,
clear_faults, reboot, live writes of the writable limits, and console lines such as
``depth 7.5``) and plant or link events (power
off for a while, the host falling silent past the watchdog, a string break, encoder loss, a
jam, food placed or removed, supply sag), and ``recover``: every cause taken away, then
clear, home and a move must reach the asked depth with the belief true. The suite runs 200
sequences (``tests/test_firmware_truth.py``); ``kirispoon report reliability`` runs 10 000
on every core, with any failure's shrunk reproduction.

Every argument is drawn over the whole range a user may pass, the omitted one included: a
move's speed over the register map's range or none at all (the default, drawn about half the
time: 10 000 sequences drawn at 1-15 mm/s never tried it, where a release out of a hold
latched a false STRING_BREAK), its timeout the driver's default or any from 50 ms to 3 s,
its depth or pull anywhere from 0 to the board's limit (its own, on its sheet: each sequence
draws one of the paper's sheets A-E, and a depth drawn on E's scale is scaled to it), every
writable register anywhere in its range (those that describe the sheet excepted: they are
the sheet, not a setting of it), targets aimed
at the edges (where the food begins, where a grip holds, the depth limit), and commands sent
without waiting, each overtaken by the next 1-250 ms later. The search aims at near misses:
each sequence's debounced margin of each detector is a ``hypothesis.target``.
"""
from __future__ import annotations

import contextlib
import inspect
import io
import math
import threading
from typing import Iterator
from unittest import mock

import hypothesis
import scipy.optimize
from hypothesis import HealthCheck, Phase, reporting, seed as hypothesis_seed, settings
from hypothesis import currently_in_test_context
from hypothesis import strategies as st
from hypothesis.stateful import (RuleBasedStateMachine, initialize, invariant, rule,
                                 run_state_machine_as_test)

import host_driver as hd
from firmware_model.firmware.limits import SHEET_REGISTERS
from firmware_model.firmware.param_store import factory_values
from firmware_model.serve.embedded_board import open_board
from firmware_model.plant import FOODS
from firmware_model.sheet.kirigami import DEFAULT_SHEET, SHEETS as SHEET_TABLE
from firmware_model.sim.margins import DetectorMargins
from firmware_model.sim.truth import BELIEF_AT_REST, TruthMonitor, pull_belief_error
from host_driver.console import Console
from protocol import params as regmap
from protocol.enums import Fault, State

SAFE_SPEED = 0.015  #: m/s: approach speed whose impact stays inside the hard limit
_SPEED = regmap.lookup("speed_limit")
#: a move's speed as a user passes it: none (the default) or any the register map allows
SPEEDS = st.one_of(st.none(), st.floats(_SPEED.minimum, _SPEED.maximum))
#: a move's timeout as a user passes it: none (the driver's default) or 50 ms to 3 s
TIMEOUTS = st.one_of(st.none(), st.floats(0.05, 3.0))
#: m: the factory sheet E's stroke and depth limits. A move's depth or pull is drawn from 0
#: to these and scaled to the sequence's sheet by its own limit over E's (1 on E, so that a
#: shrunk sequence found on E replays as it was)
STROKE_LIMIT = regmap.lookup("stroke_hard_fraction").default * DEFAULT_SHEET.dx_max
DEPTH_LIMIT = float(DEFAULT_SHEET.depth(STROKE_LIMIT))
#: the paper's sheets, one per sequence: the board is flashed for it
SHEETS = st.sampled_from(sorted(SHEET_TABLE))
#: the writable registers a sequence may write, anywhere in their range, the sheet's own
#: included: one written alone misdescribes the plant (the monitor then holds the board to
#: its hard limits and its faults' causes only, and homing names what it can measure,
#: SHEET_MISMATCH), till :meth:`TruthMachine.reflash` writes a sheet's four again
WRITABLE = tuple(par.name for par in regmap.PARAMS if par.access is regmap.Access.RW)
#: m: how far from an edge an aimed target lands (either side), down to 5 um
EDGE_OFFSETS = st.one_of(st.sampled_from([0.0, 5e-6, -5e-6, 20e-6, -20e-6]),
                         st.floats(-0.4e-3, 0.4e-3))
STEPS = 30  #: rules per sequence: every sequence runs exactly this many
#: the same in hypothesis's count, which includes the initialize rule
_HYPOTHESIS_STEPS = STEPS + 1

def board_with_monitor(food: str | None = None, fidelity: str = "default", sheet: str = "E"):
    board = open_board(sheet=sheet, food=food, fidelity=fidelity)
    return board, TruthMonitor(board)


def contact_depth(sheet, food) -> float | None:
    """m: the depth at which ``sheet`` first touches ``food`` (a :class:`FoodItem`) across
    its width, from the plant's own geometry; None for food no narrower than the flat sheet
    (it lies on it: nothing begins)."""
    if sheet.width(0.0) <= food.width:
        return None
    touch = scipy.optimize.brentq(lambda d: sheet.width(d) - food.width, 0.0, sheet.model_top)
    return float(sheet.depth(touch))


def assert_holding_at(spoon: hd.KiriSpoon, board, depth: float) -> None:
    """HOLDING at ``depth`` (m) by the board's arrival rule, and truly there."""
    sim = board.simulator
    fw = sim.firmware
    st_ = spoon.status()
    assert st_.state is State.HOLDING and st_.faults == Fault.NONE, st_
    target, count = fw.sheet.dx_for_depth(depth), fw.config.counts_to_pulley

    def spread(pull: float) -> float:  # m of depth that ``pull`` (m) either side makes
        return max(fw.depth_at(target + pull) - fw.depth_at(target),
                   fw.depth_at(target) - fw.depth_at(target - pull))
    # the board's arrival window (20 um of depth, or one count of pull where a count is
    # more), and a hundredth of a count more either way: the belief reads the PLL's
    # position, which still settles after the arrival tick (8-11 nm of pull seen)
    window = max(fw.detectors.config.arrival_depth, spread(count)) + spread(0.01 * count)
    assert abs(st_.depth - depth) <= window + 1e-9, (st_.depth, depth)
    assert abs(pull_belief_error(sim)) <= BELIEF_AT_REST, pull_belief_error(sim)




class Counts:
    """In this process: ``sequences`` started, ``complete`` (ran all ``STEPS`` rules: the
    rest are the draws hypothesis abandons when its buffer overruns, or a failure's
    shrinking), and ``steps``, the rules run in all of them."""

    sequences = 0
    complete = 0
    steps = 0
    current = 0  #: rules the running sequence has run
    seed = 0  #: the hypothesis seed of the batch running
    #: the peak of each detector's statistic in ordinary use over the sequences
    #: (:class:`firmware_model.sim.margins.DetectorMargins`)
    margins = DetectorMargins()
    #: the same, for the sequences on each sheet (by its letter)
    margins_by_sheet: dict[str, DetectorMargins] = {}


class TruthMachine(RuleBasedStateMachine):
    """Random host commands and plant events; :class:`TruthMonitor` checks every tick.
    ``fidelity``: the board's (:data:`firmware_model.plant.FIDELITIES`)."""

    fidelity = "default"

    @initialize(food=st.sampled_from([None, *sorted(FOODS)]), sheet=SHEETS)
    def start(self, food, sheet="E"):
        Counts.sequences += 1
        Counts.steps -= 1  # (and once after initialising)
        Counts.current = -1
        self.sheet = sheet
        self.board, self.monitor = board_with_monitor(food=food, fidelity=self.fidelity,
                                                      sheet=sheet)
        self.sim = self.board.simulator
        self.spoon = hd.connect("sim:", board=self.board, reply_timeout=0.05)
        self.spoon.wait_ready()
        #: this board's factory stroke and depth limits over E's, to 6 digits (what a drawn
        #: move scales by: 1 on E, where the board's float32 limits are E's within 1e-8)
        self.stroke_scale = round(self.spoon.stroke_limit / STROKE_LIMIT, 6)
        self.depth_scale = round(self.spoon.depth_limit / DEPTH_LIMIT, 6)

    def teardown(self):
        Counts.complete += Counts.current >= STEPS
        # (the search aims at the sequences that come nearest a false fault; a replay
        # outside hypothesis has no search to aim)
        if currently_in_test_context():
            for name, ratio in self.monitor.margins.debounced.items():
                hypothesis.target(ratio, label=name.value)
        seen = DetectorMargins.from_summary(self.monitor.margins.summary(
            f"sequence {Counts.sequences} of seed {Counts.seed}: "))
        Counts.margins.merge(seen)
        Counts.margins_by_sheet.setdefault(self.sheet, DetectorMargins()).merge(seen)
        self.spoon.disconnect()

    def _call(self, fn, *args):
        """A command returns, or raises a named driver error: anything else fails."""
        try:
            return fn(*args)
        except hd.KiriSpoonError as exc:
            assert type(exc).__name__ and str(exc)
            return None

    # --- host commands ------------------------------------------------------------------
    # (a timeout not drawn is the 1.5 s the shrunk sequences of the suite were found with)
    @rule(depth=st.floats(0.0, DEPTH_LIMIT), speed=SPEEDS, timeout=TIMEOUTS)
    def set_depth(self, depth, speed, timeout=1.5):
        depth *= self.depth_scale
        self._call(lambda: self.spoon.set_depth(depth, speed=speed, timeout=timeout))

    @rule(dx=st.floats(0.0, STROKE_LIMIT), speed=SPEEDS, timeout=TIMEOUTS)
    def set_displacement(self, dx, speed, timeout=1.5):
        dx *= self.stroke_scale
        self._call(lambda: self.spoon.set_displacement(dx, speed=speed, timeout=timeout))

    @rule(edge=st.sampled_from(["food", "grip", "depth_limit"]), offset=EDGE_OFFSETS,
          speed=SPEEDS)
    def edge_target(self, edge, offset, speed):
        """A target ``offset`` (m of depth) from an edge: where the food in the spoon begins
        (the plant knows it), where the board now holds (a grip's depth after a close), or
        the depth limit (past it: refused by name)."""
        if edge == "food":
            food = self.sim.plant.food
            touch = None if food is None else contact_depth(self.sim.plant.load.sheet, food)
            if touch is None:
                return  # (no food in the spoon, or one lying on it: nothing begins)
            base = touch
        elif edge == "grip":
            status = self._call(self.spoon.status)
            if status is None or not math.isfinite(status.depth):
                return  # (not homed: it holds nowhere it knows)
            base = status.depth
        else:
            base = self.spoon.depth_limit
        depth = max(0.0, base + offset)
        self._call(lambda: self.spoon.set_depth(depth, speed=speed, timeout=2.0))

    @rule(commands=st.lists(st.tuples(st.sampled_from(["set_depth", "set_displacement",
                                                         "open", "close", "stop",
                                                         *WRITABLE]),
                                       st.floats(0.0, 1.0), st.floats(1e-3, 0.25)),
                            min_size=2, max_size=4))
    def overtaken(self, commands):
        """Commands sent without waiting, each overtaken by the next ``gap`` s later (a
        move's target ``fraction`` of the board's limit; a register's name, a write at
        ``fraction`` of its range), and the last left to run its course."""
        for name, fraction, gap in commands:
            if name == "set_depth":
                self._call(lambda: self.spoon.set_depth(fraction * self.spoon.depth_limit,
                                                        wait=False))
            elif name == "set_displacement":
                self._call(lambda: self.spoon.set_displacement(
                    fraction * self.spoon.stroke_limit, wait=False))
            elif name in ("open", "close"):
                self._call(lambda: getattr(self.spoon, name)(wait=False))
            elif name == "stop":
                self._call(self.spoon.stop)
            else:
                self._write(name, fraction)
            self.spoon.link.step(gap)
        self.spoon.link.step(1.0)

    @rule(line=st.one_of(st.sampled_from(["open", "close", "stop", "status", "clear"]),
                         st.floats(0.0, 12.0).map(lambda mm: f"depth {mm:.1f}")))
    def console_line(self, line):
        """A line typed at ``kirispoon console`` (millimetres), as the console runs it."""
        self._call(lambda: Console(self.spoon, out=lambda text: None).run_line(line))

    @rule(cmd=st.sampled_from(["open", "close", "stop", "disable", "clear_faults", "status"]),
          timeout=TIMEOUTS)
    def command(self, cmd, timeout=None):
        if cmd in ("open", "close"):
            self._call(lambda: getattr(self.spoon, cmd)(timeout=timeout))
        else:
            self._call(getattr(self.spoon, cmd))

    @rule(save=st.booleans())
    def calibrate(self, save):
        """The board measures its sheet (kept, and homed on, with ``save``). On a plant
        with nothing but the sheet at the string, and geometry registers that are the
        sheet's (the fit takes its geometry from them), a result's uncertainty (and the
        field's resolution, 0.01 N/m) covers its error against the plant's stiffnesses,
        whatever else the registers say."""
        plant = self.sim.plant
        board, sheet = self.sim.firmware.sheet, plant.load.sheet
        geometry = all(abs(getattr(board, f) - getattr(sheet, f)) <= 1e-6 * getattr(sheet, f)
                       for f in ("lx0", "ly0"))
        clean = plant.food is None and plant.load.jam_at is None and \
            not plant.string.broken and not plant.encoder.lost and \
            plant.hbridge.sag == 0.0 and geometry
        result = self._call(lambda: self.spoon.calibrate(save=save))
        if result is not None and clean:
            assert abs(result.kx - sheet.kx) <= result.kx_uncertainty + 0.01, (result, sheet)
            assert abs(result.ky - sheet.ky) <= result.ky_uncertainty + 0.01, (result, sheet)

    @rule(sheet=st.one_of(st.none(), SHEETS))
    def reflash(self, sheet):
        """A lab describes its spoon anew: the drive off, the four sheet registers written
        for one of the paper's sheets (None: the plant's own), and a home."""
        values = factory_values(SHEET_TABLE[sheet] if sheet else self.sim.plant.load.sheet)
        self._call(self.spoon.disable)
        for name in SHEET_REGISTERS:
            self._call(self.spoon.set_param, name, values[regmap.BY_NAME[name].id])
        self._call(lambda: self.spoon.home(timeout=6.0))

    @rule()
    def home(self):
        self._call(lambda: self.spoon.home(timeout=6.0))

    @rule()
    def reboot(self):
        self._call(self.spoon.reboot)

    @rule(name=st.sampled_from(WRITABLE), fraction=st.floats(0.0, 1.0))
    def write_limit(self, name, fraction):
        self._write(name, fraction)

    def _write(self, name: str, fraction: float) -> None:
        """Write register ``name`` at ``fraction`` of its range on this board (a preset
        depth's top is the board's depth limit; an integer's value rounded)."""
        par = self.spoon.describe_param(name)
        value = par.minimum + fraction * (par.maximum - par.minimum)
        if par.kind is not regmap.Kind.FLOAT:
            value = round(value)
        self._call(self.spoon.set_param, name, value)

    # --- plant and link events ----------------------------------------------------------
    @rule(off=st.floats(0.001, 1.0))
    def power_cycle(self, off):
        self.sim.power_off()
        self.board.step(off)
        self.sim.power_on()

    @rule(silence=st.floats(0.6, 1.5))
    def host_silent(self, silence):
        self.board.step(silence)  # stepped beside the link: no heartbeat goes out

    @rule()
    def string_break(self):
        self.sim.plant.string.broken = True

    @rule()
    def encoder_lost(self):
        self.sim.plant.encoder.lost = True

    @rule(beyond=st.floats(0.2e-3, 8e-3))
    def jam(self, beyond):
        """An obstacle ``beyond`` (m) past the sheet's pull: ahead of it, never behind (the
        string's end can be behind the sheet, a slack string, and an obstacle set from it
        was one the sheet was already past: a 160 N spring on the string)."""
        plant = self.sim.plant
        plant.load.jam_at = plant.state.dx + beyond

    @rule(food=st.sampled_from([None, *sorted(FOODS)]))
    def food(self, food):
        plant = self.sim.plant
        item = FOODS[food] if food else None
        if item is None or plant.load.sheet.width(max(plant.state.dx, 0.0)) > item.width:
            plant.food = item  # (nothing is pushed into a spoon already closed on it)

    @rule(sag=st.floats(0.0, 2.5))
    def supply_sag(self, sag):
        self.sim.plant.hbridge.sag = sag

    @rule(depth=st.floats(0.5e-3, 10e-3))
    def recover(self, depth):
        """Take every cause away; then clear, home and a move reach the asked depth."""
        plant = self.sim.plant
        if plant.string.broken:  # a new string, fitted 1 mm slack where the pulley is now
            plant.string_offset = -plant.pulley_position - 1e-3
            self.monitor.home_void = True
        plant.string.broken = plant.encoder.lost = False
        plant.load.jam_at = None
        plant.hbridge.sag = 0.0
        plant.food = None
        # the board sees what changed first: every detector latches within 100 ms (a new
        # string fitted slack in a hold 12 ms after the rotor last paid out read as a break
        # 52 ms later; a recover that cleared after 50 ms found it latched at home)
        self.spoon.link.step(0.1)
        self.spoon.clear_faults()
        self._call(self.spoon.stop)  # (a slow move may still run; not homed: refused)
        # (a written limit may make any move slow; the drive off, as load_defaults needs
        # where a sheet register names another sheet: under a drive on the sheet, BUSY)
        self.spoon.disable()
        self.spoon.load_defaults()
        self.spoon.home(timeout=6.0)
        depth *= self.depth_scale
        self.spoon.set_depth(depth, speed=SAFE_SPEED, timeout=3.0)
        assert_holding_at(self.spoon, self.board, depth)

    @invariant()
    def link_alive(self):
        Counts.steps += 1  # (invariants run after every rule)
        Counts.current += 1
        assert not self.spoon.link.closed


#: hypothesis's own floor on the rules a sequence runs (``_min_steps``, private: where the
#: installed version has none, sequences may run short, which the counts show as incomplete;
#: the suite's test checks the floor on CI's pinned version)
_FLOOR = {"_min_steps": _HYPOTHESIS_STEPS} if "_min_steps" in inspect.signature(
    run_state_machine_as_test).parameters else {}

def _settings(examples: int) -> settings:
    """``print_blob``: a failure's report carries hypothesis's exact choice sequence
    (``@reproduce_failure``), since its printed steps alone do not always replay: hypothesis
    goes on generating for 10 s of wall clock after a first failure and shrinks for at most
    300 s, so what it prints depends on the machine's speed. Once a sequence fails, the
    batch goes straight to shrinking it: one failure a batch (``report_multiple_bugs``
    off: otherwise the search goes on for more, and a batch's target search is bounded by
    its count of sequences only while none has failed), and no ``explain`` phase (it
    traces every line each later sequence runs, several times slower). A failing batch
    ran 25 minutes where its sequences take 15 s; the shrunk sequence is the report."""
    return settings(max_examples=examples, stateful_step_count=_HYPOTHESIS_STEPS, deadline=None,
                    database=None, suppress_health_check=list(HealthCheck), print_blob=True,
                    report_multiple_bugs=False,
                    phases=[phase for phase in Phase if phase is not Phase.explain])


@contextlib.contextmanager
def _seed_alone() -> Iterator[None]:
    """Draw from the seed and hypothesis's version alone. Hypothesis (6.131 on) also draws
    floats and integers from a pool of the literals in the source of every local module
    imported (``hypothesis.internal.constants_ast``): the compiled build's modules have no
    source, an installed package counts as none (site-packages), and any edit to a literal
    anywhere changes the pool, so a seed would draw other sequences on each build and after
    each edit. Here the pool is empty (a private hook: where a version has
    none, nothing is patched and the pool stays as it was)."""
    try:
        from hypothesis.internal.conjecture import providers
        from hypothesis.internal.constants_ast import Constants
    except ImportError:  # pragma: no cover  (a version without the pool)
        yield
        return
    if not hasattr(providers, "_get_local_constants"):  # pragma: no cover
        yield
        return
    cache = getattr(providers, "CONSTANTS_CACHE", None)
    with mock.patch.object(providers, "_get_local_constants", Constants):
        if cache is not None:  # (what an earlier pool put there)
            cache.cache.clear()
        yield


#: one batch at a time in a process: a batch's counts, hypothesis's reporter and its
#: constants pool (:func:`_seed_alone`) are the process's, so two batches on two threads of
#: one worker (a dask worker of several threads) would mix their counts and their draws
_ONE_BATCH = threading.Lock()


def run_batch(args: tuple[int, int, str]) -> dict:
    """``examples`` sequences from hypothesis seed ``seed`` on boards of ``fidelity``, in
    this process (after any other batch of its threads): counts, and the first failure's
    shrunk reproduction (hypothesis's own report)."""
    with _ONE_BATCH:
        return _run_batch(*args)


def _run_batch(examples: int, seed_value: int, fidelity: str) -> dict:
    Counts.sequences = Counts.complete = Counts.steps = 0
    Counts.margins, Counts.margins_by_sheet, Counts.seed = DetectorMargins(), {}, seed_value
    out = io.StringIO()
    # (hypothesis reads the seed off the machine class it runs, not off its TestCase)
    machine = hypothesis_seed(seed_value)(type(f"TruthMachine{seed_value}", (TruthMachine,),
                                               {"fidelity": fidelity}))
    failure = None
    def report(text: object) -> None:
        out.write(f"{text}\n")
    with reporting.with_reporter(report), _seed_alone():
        try:
            run_state_machine_as_test(machine, settings=_settings(examples), **_FLOOR)
        except Exception as exc:  # a violation, shrunk: reported, not raised
            # (one failure a batch; a group, should a version still report several)
            failures = getattr(exc, "exceptions", None) or (exc,)
            failure = "\n\n".join(f"{type(e).__name__}: {e}\n" + "\n".join(
                getattr(e, "__notes__", ())) for e in failures)
            failure = f"{failure}\n{out.getvalue()}".strip()
    return {"sequences": Counts.sequences, "complete": Counts.complete, "steps": Counts.steps,
            "failure": failure, "seed": seed_value, "margins": Counts.margins.summary(),
            "margins_by_sheet": {sheet: m.summary()
                                 for sheet, m in sorted(Counts.margins_by_sheet.items())}}


def run_sequences(total: int, batch: int = 50, workers: int | None = None,
                  seed: int = 0, progress: bool = True, fidelity: str = "default") -> dict:
    """``total`` random sequences in batches on every core (hypothesis seeds ``seed``,
    ``seed + 1``, ...: repeatable) on boards of ``fidelity``, with progress; the summary
    counts sequences started and complete (all ``STEPS`` rules) and the rules run, and lists
    each failing batch's shrunk reproduction (a campaign of one part:
    :mod:`hil_stubs.campaign`, which runs it on a cluster too)."""
    from hil_stubs.campaign import run_campaign, sequence_jobs
    from hil_stubs.campaign.summary import sequences_summary
    jobs = sequence_jobs(total, batch, seed, fidelity)
    return sequences_summary(jobs, run_campaign(jobs, workers=workers, progress=progress))
