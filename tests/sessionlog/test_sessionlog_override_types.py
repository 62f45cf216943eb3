"""``teleweld replay --set section.key=value`` refuses a value of the wrong type, as serve does.

Truth: the cell's TOML configuration (``teleweld serve --config``, ``parse_config``) names the
same sections and keys and refuses these values with these words; a replay override must be
no looser than the file that configures the real cell. The settings' dataclasses check
ranges, not types, so before the check ``controller.resume_velocity_blend=maybe`` was taken
(a non-empty string: true) and ``controller.fit_delay_cycles=1.5`` ran a cell that waits a
fractional number of cycles.
"""

import pytest

from teleweld.cell import CellSettings
from teleweld.service import ConfigError, parse_config
from teleweld.sessionlog import settings_with

WRONG = [
    ("controller", "resume_velocity_blend", "maybe"),
    ("controller", "fit_delay_cycles", 1.5),
    ("controller", "method", 3),
    ("limits", "max_speed_mm_s", True),
    ("filter", "init_frames", 2.0),
    ("box", "center", 5),
    ("box", "center", [1, 2, "x"]),
]


def _as_toml(value: object) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return "[" + ", ".join(_as_toml(v) for v in value) + "]"
    return f'"{value}"' if isinstance(value, str) else repr(value)


@pytest.mark.parametrize(("section", "key", "value"), WRONG)
def test_a_wrongly_typed_override_is_refused_in_the_config_files_words(section, key, value):
    with pytest.raises(ConfigError) as configured:
        parse_config({section: {key: value}}, source="cell.toml")
    words = str(configured.value).removeprefix("cell.toml: ")
    item = f"{section}.{key}={_as_toml(value)}"
    with pytest.raises(ValueError) as overridden:
        settings_with(CellSettings(), [item])
    assert str(overridden.value) == f"--set {item!r}: {words}"


def test_well_typed_overrides_are_taken_with_the_fields_types():
    changed = settings_with(
        CellSettings(),
        [
            "limits.max_speed_mm_s=200",  # an integer for a float field: 200.0
            "controller.fit_delay_cycles=4",
            "controller.resume_velocity_blend=false",
            "box.center=[100, 0, 0]",
            "controller.method=paper",  # a bare word is a string
        ],
    )
    limits = changed.controller.limits
    assert limits.max_speed_mm_s == 200.0 and isinstance(limits.max_speed_mm_s, float)
    assert changed.controller.fit_delay_cycles == 4
    assert changed.controller.resume_velocity_blend is False
    assert changed.box.center == (100.0, 0.0, 0.0)
    assert changed.controller.method == "paper"
