"""Which harmonics the default method should have kept: an oracle over real and synthetic cases.

For every pattern case of the real track (recorded human motion, scored against what the
person did next) and of the standard suite (synthetic welds, scored against the clean
pattern), the default method is fitted once as it is, then once per harmonic h = 2 … H with
that one harmonic switched (kept if the default dropped it, dropped if it kept it) and
everything else of its choice fixed: the period, the clock or phase it follows, the
weighting. The difference of the two shape errors is what keeping h is worth on that case
(positive: keeping it helps), measured against the truth, not estimated.

Per source it prints:

- how many harmonics were judged, how many the default dropped although keeping them
  helped by more than ``--tolerance`` points of shape error ("missed"), and how many it
  kept although they hurt by more ("false keeps");
- the regret: the sum over harmonics of what the default's decision lost against the
  oracle's, in points of shape error, and per case;
- the median shape error of the default and of the best single switch per case (what a
  perfect decision on one harmonic would reach).

A selection rule is better where it lowers the regret on the real sources without raising
it on the synthetic ones. ``--set name=value`` (repeatable) judges other
:class:`~teleweld.extrapolation.TeleweldParams`, e.g. ``--set neighbour_threshold=3`` for the
rule without its neighbour threshold.

Run: .venv/bin/python benchmarks/harmonic_oracle.py [--max-harmonic 8] [--tolerance 0.3]
     [--set neighbour_threshold=3] [--no-standard] [--no-real]
     [--seed 100 --seeds 9 --patterns christmas-tree,crescent]
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import statistics
from collections import defaultdict
from collections.abc import Callable, Iterator, Mapping

import numpy as np

from teleweld.evaluate import (
    SUITES,
    continuation_truth,
    load_real_track,
    run_case,
    score_real,
    suite_cases,
    synthesize_case,
)
from teleweld.extrapolation import (
    CrossValidatedPattern,
    ExtrapolationError,
    ExtrapolationParams,
    TeleweldParams,
    teleweld_method,
)


class SwitchedHarmonic(CrossValidatedPattern):
    """The default's period choice with one harmonic switched (``switch``; None: as chosen)."""

    def __init__(self, settings: TeleweldParams, switch: int | None = None) -> None:
        super().__init__(settings)
        self.switch = switch
        self.kept: tuple[int, ...] = ()
        self.top = 0

    def estimate(self, residuals: Mapping[str, np.ndarray], params: ExtrapolationParams):
        out = super().estimate(residuals, params)
        choice = next(iter(out.values()))
        self.kept = tuple(choice.harmonic_set)
        self.top = self.settings.harmonics_tried(choice.lag * params.sample_time)
        if self.switch is None:
            return out
        switched = tuple(sorted(set(self.kept) ^ {self.switch}))
        choice = dataclasses.replace(choice, harmonic_set=switched, harmonics=max(switched))
        return dict.fromkeys(out, choice)


def _method(settings: TeleweldParams, switch: int | None):
    method = teleweld_method(settings=settings)
    method.period = SwitchedHarmonic(settings, switch)
    return method


Scorer = Callable[[object], float]


def real_cases() -> Iterator[tuple[str, str, Scorer]]:
    """(group, name, score(method) -> shape error %) of every pattern case of the real track."""
    for case in load_real_track().cases:
        if case.kind != "pattern":
            continue
        truth = continuation_truth(case.continuation[:, 1:3], case.sample_time)

        def score(method, case=case, truth=truth) -> float:
            model = method.fit(case.poses[: case.activation_index + 1])
            return float(score_real(model, case, truth)["shape_error_pct"])

        yield case.source, case.name, score


def standard_cases(
    seed: int = 0, seeds: int | None = None, patterns: tuple[str, ...] = ()
) -> Iterator[tuple[str, str, Scorer]]:
    """The same for the standard suite's pattern cases, grouped by wobble."""
    config = SUITES["standard"]
    if seeds is not None:
        config = dataclasses.replace(config, seeds=seeds)
    for case in suite_cases(config, seed):
        if case.pattern == "line" or (patterns and case.pattern not in patterns):
            continue
        weld = synthesize_case(case, config, 0.004)

        def score(method, case=case, weld=weld) -> float:
            row = run_case(case, weld, "oracle", method, config)
            if row.get("error"):
                raise ExtrapolationError(str(row["error"]))
            return float(row["shape_error_pct"])

        yield f"standard {case.wobble_mm:g} mm", f"{case.pattern} seed {case.seed}", score


@dataclasses.dataclass
class Group:
    judged: int = 0
    missed: int = 0
    false_keeps: int = 0
    regret: float = 0.0
    cases: int = 0
    default: list[float] = dataclasses.field(default_factory=list)
    best: list[float] = dataclasses.field(default_factory=list)


def judge(
    cases: Iterator[tuple[str, str, Scorer]],
    settings: TeleweldParams,
    max_harmonic: int,
    tolerance: float,
    groups: dict[str, Group],
) -> None:
    """Switch each harmonic of each case and add up the default's decisions per group."""
    for group, name, score in cases:
        base = _method(settings, None)
        try:
            default = score(base)
        except ExtrapolationError:
            continue  # refused: no harmonics to judge
        kept, top = base.period.kept, base.period.top
        g = groups[group]
        g.cases += 1
        g.default.append(default)
        best, line = default, []
        for h in range(2, min(max_harmonic, top) + 1):
            try:
                switched = score(_method(settings, h))
            except ExtrapolationError:
                continue
            gain = switched - default if h in kept else default - switched
            g.judged += 1
            if h in kept and gain < -tolerance:
                g.false_keeps += 1
            if h not in kept and gain > tolerance:
                g.missed += 1
            g.regret += max(0.0, -gain) if h in kept else max(0.0, gain)
            best = min(best, switched)
            line.append(f"h{h}{'*' if h in kept else ''}{gain:+.2f}")
        g.best.append(best)
        print(f"  {group:20s} {name[:24]:24s} {default:6.2f}  " + " ".join(line), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-harmonic", type=int, default=8)
    parser.add_argument("--tolerance", type=float, default=0.3, help="points of shape error")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--no-standard", action="store_true")
    parser.add_argument("--no-real", action="store_true")
    parser.add_argument("--seed", type=int, default=0, help="standard suite: first seed")
    parser.add_argument("--seeds", type=int, default=None, help="standard suite: how many")
    parser.add_argument("--patterns", default="", help="standard suite: e.g. christmas-tree")
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    overrides = {}
    for item in args.set:
        name, _, value = item.partition("=")
        default = getattr(TeleweldParams(), name)
        overrides[name] = type(default)(value)
    settings = TeleweldParams(**overrides)
    groups: dict[str, Group] = defaultdict(Group)
    print(f"settings: {overrides or 'defaults'}; * = kept by the default; gain of keeping h")
    if not args.no_real:
        judge(real_cases(), settings, args.max_harmonic, args.tolerance, groups)
    if not args.no_standard:
        patterns = tuple(p for p in args.patterns.split(",") if p)
        cases = standard_cases(args.seed, args.seeds, patterns)
        judge(cases, settings, args.max_harmonic, args.tolerance, groups)
    print()
    print(
        f"{'source':20s} {'cases':>5s} {'judged':>6s} {'missed':>6s} {'false':>6s} "
        f"{'regret':>7s} {'/case':>6s} {'median':>7s} {'oracle':>7s}"
    )
    for name, g in groups.items():
        print(
            f"{name:20s} {g.cases:5d} {g.judged:6d} {g.missed:6d} {g.false_keeps:6d} "
            f"{g.regret:7.2f} {g.regret / max(g.cases, 1):6.2f} "
            f"{statistics.median(g.default):7.2f} {statistics.median(g.best):7.2f}"
        )


if __name__ == "__main__":
    main()
