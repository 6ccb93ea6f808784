"""The C-level profile's attribution: each sample to the deepest frame that is the project's
code, compiled or pure, and that to its part."""
from __future__ import annotations

import pytest

from hil_stubs.reports.native_profile import NativeProfileError, owner, part_of, split

#: py-spy's raw format: a sample's frames outermost first, then its count
RAW = "\n".join([
    # a compiled method, the interpreter's reference count below it (inlined)
    "<module> (x.py:1);run_scene (firmware_model/scenes/runner.py:130);"
    "CPyDef_reduced_cycle___run (__native_firmware_model.c:190526);"
    "CPyDef_motor___DCMotor___kick (__native_firmware_model.c:1);Py_DECREF (object.h:537) 6",
    # a pure method of the truth monitor, an enum operation of the standard library below it
    "<module> (x.py:1);run_scene (firmware_model/scenes/runner.py:130);"
    "update (/site/firmware_model/sim/truth.py:181);__and__ (/usr/lib/python3.11/enum.py:1) 3",
    # the codec, in the protocol package
    "<module> (x.py:1);run_scene (firmware_model/scenes/runner.py:130);"
    "encode_payload (protocol/messages.py:300) 1",
    # start-up, outside the scene: not counted
    "<module> (x.py:1);_find_and_load (<frozen importlib._bootstrap>:1176) 50",
])


def test_a_sample_belongs_to_its_deepest_project_frame():
    assert owner(["run_scene (firmware_model/scenes/runner.py:1)",
                  "CPyDef_kirigami___Sheet___dx_for_force (f.c:1)", "PyDict_GetItem (d.c:1)"]) \
        == ("firmware_model", "kirigami", "Sheet.dx_for_force")
    assert owner(["<module> (x.py:1)", "__and__ (/usr/lib/python3.11/enum.py:1)"]) is None
    assert part_of("firmware_model", "truth") == "truth monitor"
    assert part_of("firmware_model", "motion") == "firmware"
    assert part_of("protocol", "framing") == "link: codec, endpoint"
    assert part_of("host_driver", "client") == "host driver"


def test_the_split_counts_the_scene_alone_by_function_and_part():
    out = split(RAW)
    assert out["samples"] == 10
    shares = {row["function"]: row["share"] for row in out["functions"]}
    assert shares == {"motor.DCMotor.kick": 0.6, "truth.update": 0.3,
                      "messages.encode_payload": 0.1}
    parts = {row["part"]: row["share"] for row in out["parts"]}
    assert parts == {"plant": 0.6, "truth monitor": 0.3, "link: codec, endpoint": 0.1}
    with pytest.raises(NativeProfileError, match="no sample"):
        split(RAW, root="run_batch")
