r"""TOML configs ↔ parameter objects (docs/interfaces.md).

* ``preset = "paper"`` inherits Table ``tab:parameters2`` (and the paper's simulation case);
  the keys given override it.
* ``[tire]`` applies to both axles, ``[tire.front]`` / ``[tire.rear]`` to one.
* ``--set key=value`` overrides any key (the value is read as TOML, else as a string).
* Unknown keys are errors that name the key and the allowed ones; every value is checked for
  type and range, and the message names the key path, the value and the allowed range.
* :func:`commented_config` prints a complete, commented file that loads back to the same
  parameters.

The schema :data:`SCHEMA` is the single source for validation, the commented file and the
test that enumerates every field with a bad value. It is also the one home of the defaults:

* every key of ``[initial]``, ``[controller]``, ``[input]``, ``[simulation]`` and ``[chart]``
  has its :attr:`Field.default` (:func:`default_sections`; the simulation driver reads them
  too);
* the optional keys of ``[vehicle]``, ``[model]`` and ``[tire]`` take their defaults from the
  parameter dataclasses (:class:`~singletrack.params.TireParams` and friends), so a config
  that leaves a key out and ``TireParams()`` agree;
* the physical values of a preset live in the preset (:data:`singletrack.params.PRESETS`,
  :data:`singletrack.params.PRESET_SECTIONS`).

Numbers are checked against their physical ranges, :data:`singletrack.checks.RANGES`, the
table the parameter objects use too; the allowed names of pressures, carcasses, input kinds
and schemes are read from their registries.

Modules: :mod:`.schema` (fields, checks, defaults), :mod:`.loader` (presets, overrides, the
parameter objects), :mod:`.commented` (the commented file).
"""

from __future__ import annotations

from .commented import commented_config
from .loader import Config, load_config, params_to_dict
from .schema import REQUIRED, SCHEMA, SECTIONS, TIRE_KEYS, UNSET, VEHICLE_KEYS, Field, default_sections

__all__ = ["Config", "load_config", "commented_config", "SCHEMA", "SECTIONS", "params_to_dict", "default_sections",
           "TIRE_KEYS", "VEHICLE_KEYS", "Field", "REQUIRED", "UNSET"]
