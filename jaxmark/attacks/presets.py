"""The registry of attack presets: named ``(function, params)`` pairs, in sets.

A preset runs as ``function(vertices, faces, **params, seed=seed)``. The sets
(:data:`PRESET_SETS`):

* ``paper``: :data:`PAPER_ATTACKS`, Table I of Konstantinides et al. (IEEE TMM
  2009), attacks A-K, each followed by a random similarity;
* ``liris``: :data:`LIRIS_ATTACKS`, the LIRIS benchmark (Wang et al., SMI 2010);
* ``table3``: :data:`TABLE3_ATTACKS`, the paper's Table III (simplification and
  noise, no similarity after them).

:func:`resolve_presets` turns a spec (``"paper"``, ``"A,B,E"``, ``"table3,noise_0.1"``)
into preset names, :func:`preset` gives one preset, and :func:`find_attack` also
takes the name of a bare function of :data:`jaxmark.attacks.ATTACKS` (no params).
The evaluation (``jaxmark evaluate --attacks``) and ``jaxmark attack`` both read
this registry.
"""

from __future__ import annotations

from collections.abc import Callable

from .combined import liris_attacks, paper_attacks, table3_attacks

__all__ = [
    "LIRIS_ATTACKS",
    "PAPER_ATTACKS",
    "PRESETS",
    "PRESET_SETS",
    "TABLE3_ATTACKS",
    "find_attack",
    "preset",
    "resolve_presets",
]

Preset = tuple[Callable, dict]

PAPER_ATTACKS: dict[str, Preset] = paper_attacks(similarity=True)
LIRIS_ATTACKS: dict[str, Preset] = liris_attacks()
TABLE3_ATTACKS: dict[str, Preset] = table3_attacks()

#: The preset sets by name; a name of a set stands for all its presets in a spec.
PRESET_SETS: dict[str, dict[str, Preset]] = {
    "paper": PAPER_ATTACKS,
    "liris": LIRIS_ATTACKS,
    "table3": TABLE3_ATTACKS,
}

#: Every preset by name (the names of the sets do not overlap).
PRESETS: dict[str, Preset] = {k: v for s in PRESET_SETS.values() for k, v in s.items()}

#: A single letter A..K stands for the paper's attack of that row of Table I.
_LETTERS = {name.split("_", 1)[0]: name for name in PAPER_ATTACKS}


def resolve_presets(spec: str) -> tuple[str, ...]:
    """Preset names from a comma list of set names (``paper``, ``liris``, ``table3``),
    letters A..K (the rows of Table I: ``"A,B,E,H"``) and preset names, in order and
    without repeats. ValueError for an unknown part (listing the known ones) or an
    empty list."""
    out: list[str] = []
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        if part in PRESET_SETS:
            names = list(PRESET_SETS[part])
        elif part in PRESETS:
            names = [part]
        elif len(part) == 1 and part.upper() in _LETTERS:
            names = [_LETTERS[part.upper()]]
        else:
            sets = ", ".join(PRESET_SETS)
            raise ValueError(
                f"unknown attack {part!r}; give {sets}, a letter A-K or one of: "
                + ", ".join(sorted(PRESETS))
            )
        out.extend(n for n in names if n not in out)
    if not out:
        raise ValueError("no attack given")
    return tuple(out)


def preset(name: str) -> Preset:
    """``(function, params)`` of the preset ``name`` (params a fresh dict); ValueError
    for an unknown name."""
    try:
        fn, params = PRESETS[name]
    except KeyError:
        raise ValueError(
            f"unknown attack preset {name!r}; choose one of: {', '.join(sorted(PRESETS))}"
        ) from None
    return fn, dict(params)


def find_attack(name: str) -> Preset:
    """``(function, params)`` of a preset, or of a bare function of
    :data:`jaxmark.attacks.ATTACKS` with no params; ValueError for an unknown name."""
    if name in PRESETS:
        return preset(name)
    from . import ATTACKS

    if name in ATTACKS:
        return ATTACKS[name], {}
    names = ", ".join(sorted(ATTACKS) + sorted(PRESETS))
    raise ValueError(f"unknown attack {name!r}; choose one of: {names}")
