"""Helpers of the harness tests: the small evaluation's configuration, as API and CLI.

A bumpy blob (2,562 vertices), K = 3, N_H = 8, attacks A and B, 2 trials, 3
wrong keys, 200 batch sequences, Table II at c = 0.01 only.
"""

from pathlib import Path

from jaxmark import Params
from jaxmark.evaluate import EvalConfig, Settings, resolve_attacks

SMALL = dict(trials=2, wrong_keys=3, h0_sequences=200, mrms_samples=2000, attacks="A,B")


def small_settings() -> Settings:
    return Settings(
        params=Params(n_patches=3, n_high=8),
        wrong_keys=SMALL["wrong_keys"],
        h0_sequences=SMALL["h0_sequences"],
        mrms_samples=SMALL["mrms_samples"],
        seed=0,
    )


def small_config(mesh: Path, out: Path, **changes) -> EvalConfig:
    """The baseline's configuration through the API (``changes`` override fields)."""
    kw = dict(
        meshes=(str(mesh),),
        attacks=resolve_attacks(SMALL["attacks"]),
        trials=SMALL["trials"],
        out=out,
        settings=small_settings(),
        strengths=(0.01,),
        workers=1,
        progress=False,
        plots=False,
    )
    kw.update(changes)
    return EvalConfig(**kw)


def small_argv(mesh: Path, out: Path) -> list[str]:
    """The baseline's configuration as ``jaxmark evaluate`` arguments."""
    return [
        "evaluate", "--meshes", str(mesh), "--attacks", SMALL["attacks"],
        "--trials", str(SMALL["trials"]), "--wrong-keys", str(SMALL["wrong_keys"]),
        "--h0-sequences", str(SMALL["h0_sequences"]), "--strengths", "0.01",
        "--mrms-samples", str(SMALL["mrms_samples"]), "--patches", "3", "--n-high", "8",
        "--workers", "1", "--no-progress", "--out", str(out),
    ]  # fmt: skip


TIMING_FIELDS = {
    "embed_s", "mrms_s", "attack_s", "prepare_s", "detect_s", "seconds", "seconds_per_key",
}  # fmt: skip


def stripped_records(out: Path) -> dict:
    """The records of a run by key, without their timing fields."""
    from jaxmark.evaluate.store import RecordStore, record_key

    with RecordStore(out / "records.jsonl") as st:
        return {record_key(r): {k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in st}
