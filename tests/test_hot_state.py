"""Every field of each part the fused cycle runs is marked hot or config; each part's hot
record is exactly its hot fields, and loading a record then storing one gives it back."""
from __future__ import annotations

import dataclasses

import pytest

from firmware_model import hot_state
from firmware_model.firmware.axis import Firmware, FirmwareHot
from firmware_model.firmware.config import BoardConfig
from firmware_model.firmware.current_loop import CurrentLoop, CurrentLoopHot, ThermalHot, \
    ThermalModel
from firmware_model.firmware.encoder_decoder import EncoderDecoder, EncoderHot
from firmware_model.firmware.tension_observer import MomentumHot, MomentumObserver, \
    ObserverHot, TensionObserver
from firmware_model.plant import Plant
from firmware_model.plant.encoder import Encoder, EncoderCounterHot
from firmware_model.plant.plant import PlantHot, PlantState

#: each part class, its hot record, and a fresh instance
PARTS = [
    (EncoderDecoder, EncoderHot, lambda: EncoderDecoder(BoardConfig())),
    (TensionObserver, ObserverHot, lambda: TensionObserver(BoardConfig())),
    (MomentumObserver, MomentumHot, lambda: MomentumObserver(BoardConfig())),
    (CurrentLoop, CurrentLoopHot, lambda: CurrentLoop(BoardConfig())),
    (ThermalModel, ThermalHot, ThermalModel),
    (Encoder, EncoderCounterHot, Encoder),
    (Plant, PlantHot, Plant),
]


def _hot_names(part_class: type) -> list[str]:
    """The part's hot fields, a hot field holding a record of its own (the plant's state)
    expanded into that record's fields."""
    names = []
    for f in dataclasses.fields(part_class):
        if f.metadata.get("role") != hot_state.HOT:
            continue
        if f.name == "state" and part_class is Plant:
            names += [g.name for g in dataclasses.fields(PlantState)]
        else:
            names.append(f.name)
    return names


@pytest.mark.pure_modules
@pytest.mark.parametrize("part_class, record, make", PARTS, ids=lambda x: getattr(x, "__name__", ""))
def test_every_field_is_marked_and_the_record_is_the_hot_fields(part_class, record, make):
    roles = hot_state.roles(part_class)
    unmarked = [name for name, role in roles.items() if role not in (hot_state.HOT,
                                                                       hot_state.CONFIG)]
    assert not unmarked, f"{part_class.__name__}: unmarked fields {unmarked}"
    assert sorted(record._fields) == sorted(_hot_names(part_class))
    # (and no attribute outside the fields: state set in __post_init__ must be a field too)
    extra = set(vars(make())) - set(roles)
    assert not extra, f"{part_class.__name__}: attributes outside its fields {extra}"


@pytest.mark.parametrize("part_class, record, make", PARTS, ids=lambda x: getattr(x, "__name__", ""))
def test_load_then_store_gives_the_record_back_field_by_field(part_class, record, make):
    part = make()
    # all different from each other and from the defaults (a flag set, as its type is)
    values = record(*(True if record.__annotations__[name] in ("bool", bool) else 1000 + k
                      for k, name in enumerate(record._fields)))
    part.load_hot(**values._asdict())
    assert part.hot() == values
    for name, value in values._asdict().items():  # each field landed on its own name
        where = part.state if part_class is Plant and hasattr(part.state, name) else part
        assert getattr(where, name) == value, name


def test_the_firmware_record_round_trips():
    fw = Firmware()
    values = FirmwareHot(cycle=7, duty=0.25, supply=4.9, i_meas=0.125)
    fw.load_hot(**values._asdict())
    assert fw.hot() == values and (fw.cycle, fw.duty, fw.supply, fw.i_meas) == values


def test_decimation_is_public_and_checked():
    assert BoardConfig().decimation == 10
    from firmware_model.errors import ConfigError
    with pytest.raises(ConfigError):
        BoardConfig(pwm_rate=10_000, depth_rate=3_000)
