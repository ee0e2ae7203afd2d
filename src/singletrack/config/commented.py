"""A complete, commented config that loads back to the same parameters."""

from __future__ import annotations

from .loader import Config, load_config
from .schema import SCHEMA, SECTIONS, TIRE_KEYS, VEHICLE_KEYS

__all__ = ["commented_config"]


# ------------------------------------------------------------------------------------------
# commented output
# ------------------------------------------------------------------------------------------


def _toml_value(v) -> str:
    """One TOML value on one line (tables inline)."""
    import tomli_w

    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return tomli_w.dumps({"v": v}).split("=", 1)[1].strip()


def commented_config(preset: str = "paper", cfg: Config | None = None) -> str:
    """A complete, commented TOML config that loads back to the same parameters."""
    cfg = cfg if cfg is not None else load_config(preset=preset)
    r = cfg.resolved
    lines = [
        "# singletrack configuration (docs/interfaces.md). Units are SI; angles in rad.",
        f"# Generated from preset {preset!r}. Every key is listed; delete what you do not change",
        '# and keep `preset = "..."` to inherit the rest.',
        f"preset = {_toml_value(preset)}",
        "",
    ]

    def section(title, table, fields):
        lines.append(f"[{title}]")
        for k, f in fields.items():
            doc = f.doc + (f"; allowed: {f.allowed()}" if f.allowed is not None else "")
            if k in table:
                lines.append(f"# {doc}")
                lines.append(f"{k} = {_toml_value(table[k])}")
            elif f.optional:
                lines.append(f"# {doc}  (optional, unset)")
            elif f.has_default:
                lines.append(f"# {doc}  (optional, default {_toml_value(f.default)})")
        lines.append("")

    section("vehicle", r["vehicle"], VEHICLE_KEYS)
    section("model", r["model"], SCHEMA["model"])
    lines.append("# [tire] would apply to both axles; [tire.front] / [tire.rear] to one.")
    for axle in ("front", "rear"):
        section(f"tire.{axle}", r["tire"][axle], TIRE_KEYS)
    for sec in SECTIONS:
        section(sec, r[sec], SCHEMA[sec])
    return "\n".join(lines)
