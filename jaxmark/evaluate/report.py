"""The evaluation's outputs from its records: ``summary.json``, ``tables.md`` (Tables
I and II and the details, and for each baseline method its Table I, bit error
rates and MRMS), ``timings.md``/``timings.json`` and ``plots/*.png`` (the
spheroidal scheme's). Nothing but the timings depends on timing, so an
interrupted and resumed run writes the same tables as an uninterrupted one."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from jaxmark.evaluate import trials as T
from jaxmark.evaluate.config import EvalConfig, RunResult, resolve_baselines
from jaxmark.evaluate.files import atomic_write_text
from jaxmark.evaluate.store import DEFAULT_METHOD, RecordStore, json_ready
from jaxmark.evaluate.summary import collect_cells, summarize, timing_summary
from jaxmark.evaluate.tables import (
    METHOD_LABELS,
    baseline_mrms_table,
    ber_table,
    details_table,
    table_one,
    table_two,
    timing_table,
)

__all__ = ["baseline_markdown", "scheme_markdown", "tables_markdown", "write_outputs"]


def tables_markdown(summary: dict, config: EvalConfig) -> str:
    """The ``tables.md`` text: settings, Table I (both H0), Table II, details; and for
    each baseline method its sections (:func:`baseline_markdown`)."""
    methods = T.check_methods(config.methods)
    if methods == (DEFAULT_METHOD,):
        return scheme_markdown(summary, config)
    parts = ["# Evaluation: " + ", ".join(methods), ""]
    if DEFAULT_METHOD in methods:
        text = scheme_markdown(summary, config).split("\n", 1)[1]
        parts += [f"# {METHOD_LABELS[DEFAULT_METHOD]}: Tables I and II", text]
    baselines = resolve_baselines(config)
    for m in methods:
        if m != DEFAULT_METHOD:
            parts.append(baseline_markdown(m, summary["methods"][m], config, baselines[m]))
    return "\n".join(parts)


def baseline_markdown(method: str, msum: dict, config: EvalConfig, baseline) -> str:
    """A baseline's sections of ``tables.md``: Table I (EER of the bit correlation, both
    H0), the bit error rate per attack, the MRMS of its embeddings and the details."""
    s = config.settings
    p = baseline.params
    return "\n".join([
        f"# {METHOD_LABELS.get(method, method)}: `{method}`",
        "",
        f"{p.n_bits} bits, alpha = {p.alpha:g}, norms from the {p.centre} centroid, "
        f"delta_k = {p.delta_k:g}, {p.max_passes} passes at most; run seed {s.seed}. "
        f"Detection statistic: the correlation of the extracted and embedded bits "
        f"(2 matches / {p.n_bits} - 1), Pfa from the binomial tail. Per cell: "
        f"{config.trials} trials (keys); H0 per trial: {s.wrong_keys} wrong keys on the "
        f"attacked marked mesh and the right key on the attacked unmarked mesh, and "
        f"{s.h0_sequences} random payloads against the right key's extraction.",
        "",
        f"## {method}: Table I, EER of the bit correlation, H0 = wrong keys + unmarked mesh",
        "",
        table_one({"cells": msum["cells"]}, "full", paper=False),
        "",
        f"## {method}: Table I, H0 = random payloads against the right key's extraction",
        "",
        table_one({"cells": msum["cells"]}, "batch", paper=False),
        "",
        f"## {method}: bit error rate after each attack (mean over the trials, max)",
        "",
        ber_table(msum["cells"]),
        "",
        f"## {method}: MRMS of the embeddings (median, range)",
        "",
        baseline_mrms_table(msum["embeddings"]),
        "",
        f"## {method}: details per cell (D = bit correlation)",
        "",
        details_table({"cells": msum["cells"]}),
        "",
    ])  # fmt: skip


def scheme_markdown(summary: dict, config: EvalConfig) -> str:
    s = config.settings
    p = s.params
    mt = config.mrms_trials if config.mrms_trials is not None else config.trials
    return "\n".join([
        "# Evaluation: Tables I and II",
        "",
        f"Scheme: K = {p.n_patches}, N_L = {p.n_low}, N_H = {p.n_high}, c = {p.strength:g}, "
        f"t_min = {p.t_min:g}; run seed {s.seed}.",
        f"Per cell (mesh x attack): {config.trials} trials (keys), each followed by the "
        f"attack with its own seed; H0 per trial: {s.wrong_keys} full wrong keys on the "
        f"attacked marked mesh and the right key on the attacked unmarked mesh "
        f"({config.trials * (s.wrong_keys + 1)} detections a cell), and "
        f"{s.h0_sequences} random watermark sequences against the right key's patches "
        f"({config.trials * s.h0_sequences} a cell). Table II: {mt} embeddings per "
        f"strength, MRMS over {s.mrms_samples} samples a side.",
        "",
        "## Table I: EER of D_L, H0 = full wrong keys + unmarked mesh, ours (paper)",
        "",
        table_one(summary, "full"),
        "",
        "## Table I, paper's protocol: H0 = random sequences on the right key's patches",
        "",
        table_one(summary, "batch"),
        "",
        "EER: Gaussian fit of each sample (Sec. V), computed in log space. † some H1",
        "detections placed no patch (D = NaN), left out of the fit: see the details.",
        "",
        "## Table II: median MRMS of the embeddings, ours (paper)",
        "",
        table_two(summary),
        "",
        "## Details per cell",
        "",
        details_table(summary),
        "",
    ])  # fmt: skip


def write_outputs(config: EvalConfig, out: Path, meshes, new_records, failures, t_start,
                  baselines=None) -> RunResult:  # fmt: skip
    """Write the summary, tables, timings and plots of the records in ``out``; the
    :class:`RunResult` of a run that made ``new_records`` and ``failures``."""
    store = RecordStore(out / "records.jsonl")
    records = list(store)
    store.close()
    names = list(meshes)
    methods = T.check_methods(config.methods)
    baselines = resolve_baselines(config) if baselines is None else baselines
    mt = config.mrms_trials if config.mrms_trials is not None else config.trials
    summary = summarize(records, names, config.attacks, config.trials, config.strengths, mt,
                        methods, {m: (b.strength,) for m, b in baselines.items()})  # fmt: skip
    files = []
    path = out / "summary.json"
    atomic_write_text(path, json.dumps(json_ready(summary), indent=1, sort_keys=True) + "\n")
    files.append(path)
    path = out / "tables.md"
    atomic_write_text(path, tables_markdown(summary, config))
    files.append(path)
    timings = timing_summary(records, config.settings.params.strength)
    text = "# Measured seconds (medians over the stored records)\n\n" + timing_table(timings)
    if methods != (DEFAULT_METHOD,):
        all_timings = {DEFAULT_METHOD: timings} if DEFAULT_METHOD in methods else {}
        text = "# Measured seconds (medians over the stored records)\n"
        for m in methods:
            if m != DEFAULT_METHOD:
                all_timings[m] = timing_summary(records, baselines[m].strength, m)
            text += f"\n## {m}\n\n" + timing_table(all_timings[m]) + "\n"
        timings = all_timings
    path = out / "timings.md"
    atomic_write_text(path, text.rstrip("\n") + "\n")
    files.append(path)
    atomic_write_text(out / "timings.json", json.dumps(json_ready(timings), indent=1) + "\n")
    files.append(out / "timings.json")
    if config.plots and DEFAULT_METHOD in methods:
        try:
            from jaxmark.evaluate.plots import write_plots

            cells = collect_cells(records, names, config.attacks, config.trials)
            files.extend(write_plots(cells, out / "plots"))
        except ImportError:
            print("jaxmark evaluate: matplotlib is not installed; plots skipped", file=sys.stderr)
    return RunResult(summary, new_records, failures, files, time.perf_counter() - t_start)
