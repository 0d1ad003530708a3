"""The failure modes of closed-loop runs, named from their summaries (random-targets' report).

A run's mode is read from its row alone (outcome, reason, final e_mean, the threshold, the task's
initial e_mean):

- `ok`: converged with a final e_mean below 5 mm;
- `converged above 5 mm`: below 0.01 L but not below 5 mm (the threshold stop rule ends at the
  first iteration under 0.01 L);
- `stalled near the target`: the budget ran out with a final e_mean below twice 0.01 L (a
  residual the loop did not remove);
- `stalled far from the target`: the budget ran out with a larger final e_mean (the loop lost
  its way or the shape is out of its reach from where it went);
- `plant failed: <cause>`: the plant could not go on, its cause read from the reason (the cable
  pulled apart, fell through the table, the contact solver failed, the state blew up);
- `error: <type>`: the run raised.

Each row also gets how much of its initial error it removed (`removed_share`).
"""

import statistics

from dlo_drake.studies.base import CONTROLLERS
from dlo_drake.studies.reporting import CONTROLLER_LABELS, has_result, markdown_table, matching, mm

OK = "ok"
CONVERGED_ABOVE = "converged above 5 mm"
# A budget-exhausted run below this many thresholds stalled near its target.
NEAR_THRESHOLDS = 2.0
# Reason text -> the plant failure's cause, first match (dlo_drake.plants.multibody_cable).
_PLANT_CAUSES = (
    ("max_stretch", "cable pulled apart (an end off its tool by more than max_stretch)"),
    ("fell through", "cable fell through the table"),
    ("not finite", "state not finite"),
    ("settle", "cable did not settle"),
    ("equilibrium", "no equilibrium"),
)


def failure_mode(summary: dict, success_m: float) -> str:
    """The run's mode (module docstring); `success_m` is the second success level, m."""
    outcome = summary.get("outcome")
    reason = str(summary.get("reason", ""))
    if outcome == "error" or not has_result(summary):
        return "error: " + reason.split(":", 1)[0]
    if outcome == "plant_failed":
        lowered = reason.lower()
        cause = next((text for key, text in _PLANT_CAUSES if key in lowered), None)
        return "plant failed: " + (cause or f"contact solver or other ({reason[:60]})")
    e_mean = summary["e_mean_m"]
    if summary.get("converged"):
        return OK if e_mean < success_m else CONVERGED_ABOVE
    if e_mean < NEAR_THRESHOLDS * summary["threshold_m"]:
        return "stalled near the target"
    return "stalled far from the target"


def removed_share(summary: dict) -> float | None:
    """The share of the task's initial e_mean the run removed (1: all, < 0: it grew), or None
    without a result."""
    initial = summary.get("initial_e_mean_m")
    if not has_result(summary) or not initial:
        return None
    return 1.0 - summary["e_mean_m"] / initial


def failure_mode_lines(summaries: list[dict], stops: tuple, success_m: float) -> list[str]:
    """The report's section: the runs' modes per stop rule and controller (markdown), the
    paper's controller against ours on the same tasks and planners, and the runs that did not
    succeed at `success_m` (m)."""
    modes = {s["run_id"]: failure_mode(s, success_m) for s in summaries}
    names = sorted(set(modes.values()), key=lambda m: (m != OK, m))
    columns = [(stop, c) for stop in stops for c in CONTROLLERS]
    rows = []
    for name in names:
        row = [name]
        for stop, controller in columns:
            runs = matching(summaries, stop=stop, controller=controller)
            count = sum(modes[s["run_id"]] == name for s in runs)
            shares = [
                removed_share(s) for s in runs if modes[s["run_id"]] == name and has_result(s)
            ]
            shares = [v for v in shares if v is not None]
            row.append(
                f"{count}" + (f" ({100 * statistics.median(shares):.0f} %)" if count else "")
            )
        rows.append(row)
    lines = [
        "## Failure modes",
        "",
        "Every run's mode, named from its row (`dlo_drake/studies/failure_modes.py`): runs per "
        "stop rule and controller, in brackets the median share of the task's initial e_mean "
        "the runs of that mode removed.",
        "",
        markdown_table(["mode", *(f"{stop}, {CONTROLLER_LABELS[c]}" for stop, c in columns)], rows),
        "",
        "The paper's controller against ours on the same task and planner (success: final "
        f"e_mean < 0.01 L / < {mm(success_m, 0)} mm):",
        "",
    ]
    pairs = []
    for stop in stops:
        by_key = {}
        for s in matching(summaries, stop=stop):
            by_key.setdefault((s["target"], s["planner"]), {})[s["controller"]] = s
        both = [v for v in by_key.values() if set(v) >= set(CONTROLLERS)]
        for level, test in (
            ("0.01 L", lambda s: bool(s.get("converged"))),
            (f"{mm(success_m, 0)} mm", lambda s: has_result(s) and s["e_mean_m"] < success_m),
        ):
            ours = [test(v["ours"]) for v in both]
            paper = [test(v["paper"]) for v in both]
            pairs.append(
                [
                    stop,
                    level,
                    len(both),
                    sum(a and b for a, b in zip(ours, paper, strict=True)),
                    sum(a and not b for a, b in zip(ours, paper, strict=True)),
                    sum(b and not a for a, b in zip(ours, paper, strict=True)),
                    sum(not (a or b) for a, b in zip(ours, paper, strict=True)),
                ]
            )
    lines += [
        markdown_table(
            ["stop", "success", "pairs", "both", "only ours", "only paper's", "neither"], pairs
        ),
        "",
    ]
    failed = [s for s in summaries if modes[s["run_id"]] not in (OK, CONVERGED_ABOVE)]
    if failed:
        lines += ["The runs that did not converge:", ""]
        for s in sorted(failed, key=lambda s: (modes[s["run_id"]], s["run_id"])):
            result = (
                f"{mm(s['e_mean_m'])} mm after {s['iterations']} iterations"
                if has_result(s)
                else "no result"
            )
            lines.append(
                f"- `{s['run_id'].split('/', 1)[1]}`: {modes[s['run_id']]}; {result}"
                + (f"; {s['failed_solves']} failed solves" if s.get("failed_solves") else "")
                + (f"; {s['reason']}" if s.get("outcome") not in ("converged",) else "")
            )
        lines.append("")
    return lines
