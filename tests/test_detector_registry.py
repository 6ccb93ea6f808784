"""The detector registry (:mod:`firmware_model.firmware.detector_registry`): each detector
declared once, and what reports on the detectors iterates it."""
from __future__ import annotations

import ast
import dataclasses
import inspect
import pathlib
import re
import textwrap

import pytest
import firmware_model
import host_driver as hd
from firmware_model.firmware.detector_registry import BY_DETECTOR, REGISTRY, Detector
from firmware_model.firmware import detectors
from firmware_model.firmware.detectors import DetectorConfig
from firmware_model.firmware.faults import ACTIONS
from firmware_model.sim import margins
from hil_stubs.reports import detector_latency
from hil_stubs.reports.truth_sequences import board_with_monitor
from protocol.enums import Fault

SPEC = pathlib.Path(__file__).parents[1] / "protocol" / "SPEC.md"
CONFIG_FIELDS = {f.name for f in dataclasses.fields(DetectorConfig)}


def test_every_detector_is_declared_once_with_a_real_config_slice():
    assert [spec.detector for spec in REGISTRY] == list(Detector)
    assert set(BY_DETECTOR) == set(Detector)
    for spec in REGISTRY:
        assert set(spec.config) <= CONFIG_FIELDS, (spec.label, set(spec.config) - CONFIG_FIELDS)
        if spec.debounce is not None:
            assert spec.debounce in spec.config and \
                isinstance(getattr(DetectorConfig(), spec.debounce), int), spec.label
        assert spec.fault == Fault.NONE or spec.fault in ACTIONS, spec.label
        assert spec.statistic and spec.gates and spec.takes, spec.label


#: the firmware's component for each detector it tests itself (ENCODER is the decoder's own;
#: ARRIVAL and GRIP_SETTLE are their rows' debounces, read in motion and grip)
COMPONENTS = {Detector.CONTACT: detectors.ContactTest,
              Detector.STRING_BREAK: detectors.StringBreakTest,
              Detector.JAM: detectors.JamTest,
              Detector.UNDERVOLTAGE: detectors.UndervoltageTest}


def _config_reads(cls: type) -> set[str]:
    """The :class:`DetectorConfig` fields a class's source reads (``c.x``,
    ``self.config.x``, ``config.x``)."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    return {node.attr for node in ast.walk(tree)
            if isinstance(node, ast.Attribute) and node.attr in CONFIG_FIELDS}


@pytest.mark.pure_modules
@pytest.mark.parametrize("detector", list(COMPONENTS), ids=lambda d: d.value)
def test_each_detector_component_reads_only_its_config_slice(detector):
    spec = BY_DETECTOR[detector]
    reads = _config_reads(COMPONENTS[detector])
    assert spec.debounce in reads
    assert reads <= set(spec.config), reads - set(spec.config)
    # (the search sees a read outside the slice: the jam test's reads are not contact's)
    assert not _config_reads(detectors.JamTest) <= set(BY_DETECTOR[Detector.CONTACT].config)


def test_the_margins_the_latency_report_and_spec_iterate_the_registry():
    """The monitor's margins, its summary, the latency cases and SPEC's margin table carry
    every detector, in the registry's order, with the registry's statistic."""
    assert margins.DETECTORS == tuple(Detector)
    assert margins.CAUSES == {spec.detector: spec.causes for spec in REGISTRY}
    assert set(detector_latency.CASES) == set(Detector)
    assert all(detector_latency.CASES[d] for d in Detector)
    board, monitor = board_with_monitor(fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(4e-3)
    summary = monitor.margins.summary()
    assert list(summary) == [spec.detector.value for spec in REGISTRY]
    assert monitor.margins.peaks[Detector.ENCODER] > 0.0  # (a move counts: it looked)
    back = margins.DetectorMargins.from_summary(summary)
    assert back.debounced == monitor.margins.debounced
    table = re.findall(r"^  \| ([a-z ]+) \| ([^|]+) \|", SPEC.read_text(), re.MULTILINE)
    rows = [(name, stat.strip()) for name, stat in table if name.strip() in
            {spec.label for spec in REGISTRY}]
    assert rows == [(spec.label, spec.statistic) for spec in REGISTRY]


def test_the_firmware_keys_its_statistics_by_the_registry_not_by_strings():
    """``Detectors.ratios`` is keyed by :class:`Detector`: no string key is written."""
    source = (pathlib.Path(firmware_model.__file__).parent / "firmware" /
              "detectors.py").read_text()
    assert "ratios[Detector." in source
    assert not re.search(r"ratios\[['\"]", source)


def test_an_impact_past_the_hard_limit_on_the_opt_out_is_no_ordinary_use():
    """``impact_envelope`` 0 lets a close at 120 mm/s strike an almond at 7 N, past the jam
    test's 6 N level: a real tension, whatever the test then says. The margins, which
    measure how near ordinary use comes to a false fault, leave those ticks out (they read
    the jam test at 0.995 of its level as the impact decayed)."""
    board, monitor = board_with_monitor(food="almond", fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.open()
        for name, value in (("impact_envelope", 0.0), ("current_limit", 0.85),
                            ("speed_limit", 0.12)):
            spoon.set_param(name, value)
        with pytest.raises(hd.KiriSpoonError):
            spoon.set_depth(11e-3)
        assert Fault.JAM in spoon.status().faults
    assert monitor.opted_out_peak > 6.0  # (N: the jam test's level at the factory limit)
    assert monitor.margins.debounced[Detector.JAM] < 0.5
