"""What the ``jaxmark`` commands share: the one-line user error, the key from
``--key``, ``--key-file`` or ``JAXMARK_KEY``, and the scheme's parameters from the
options (:mod:`jaxmark.cli` and :mod:`jaxmark.cli_research` use them)."""

from __future__ import annotations

import os
from pathlib import Path


class CLIError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def key_from(args) -> str:
    """The key: ``--key``, ``--key-file`` or ``JAXMARK_KEY``, in that order."""
    given = [k for k in ("key", "key_file") if getattr(args, k, None)]
    if len(given) > 1:
        raise CLIError("give the key once: --key or --key-file, not both")
    if args.key:
        return args.key
    if args.key_file:
        path = Path(args.key_file)
        try:
            data = path.read_text(encoding="utf-8").strip()
        except OSError as exc:
            raise CLIError(f"cannot read key file {path}: {exc.strerror or exc}") from exc
        if not data:
            raise CLIError(f"key file {path} is empty")
        return data
    env = os.environ.get("JAXMARK_KEY")
    if env:
        return env
    raise CLIError("no key: give --key, --key-file or set JAXMARK_KEY")


def params_from(args):
    """The scheme's Params from the options (and ``--tuned``'s strengths)."""
    from jaxmark.scheme.params import Params

    changes = {}
    for name, attr in (("strength", "strength"), ("patches", "n_patches"),
                       ("n_low", "n_low"), ("n_high", "n_high"),
                       ("analysis", "analysis"), ("lattice_floor", "lattice_floor"),
                       ("lattice_ceiling", "lattice_ceiling"),
                       ("layout_forks", "layout_forks"),
                       ("compensation", "compensation")):  # fmt: skip
        value = getattr(args, name, None)
        if value is not None:
            changes[attr] = value
    if getattr(args, "no_high_band", False):
        changes["high_band"] = False
    tuned_path = getattr(args, "tuned", None)
    if tuned_path:
        from jaxmark.tune.strengths import TunedStrengths

        if changes.get("strength") is not None:
            raise CLIError("--tuned and --strength both set the strengths; give one")
        try:
            tuned = TunedStrengths.load(tuned_path)
        except FileNotFoundError:
            raise CLIError(f"{tuned_path}: tuned-strengths file not found") from None
        except (ValueError, TypeError, KeyError) as exc:
            raise CLIError(f"{tuned_path}: not a tuned-strengths file ({exc})") from None
        try:  # the base parameters saved with the strengths, then the options given
            return tuned.params().replace(**changes)
        except ValueError as exc:
            raise CLIError(f"{tuned_path}: {exc}") from None
    return Params(**changes)
