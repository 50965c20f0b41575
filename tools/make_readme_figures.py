"""Regenerate the README figures (1, 3 and 5) for the paper mission.

Usage (from the repository root)::

    python tools/make_readme_figures.py [--mission missions/paper-nfz.yaml] [--out tools/readme_figures]

Plans the mission with :func:`gcsplan.plan` and writes ``fig1_trajectory_local.png``,
``fig3_clearance.png`` and ``fig5_search.png`` into ``tools/readme_figures/``; README.md embeds
them by relative path. The PNGs carry no time or version metadata, so rerunning on the same
platform rewrites identical bytes unless the plan or the drawing code changed.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:  # run as a script from a checkout without installing
    sys.path.insert(0, str(REPO))

from gcsplan import load_mission, plan  # noqa: E402
from gcsplan.report.figures import FIGURE_NAMES, figure_clearance, figure_local, figure_search, save_figure  # noqa: E402


def main(argv: Sequence[str] | None = None) -> int:
    """Plan the mission and write the three README figures; 0 on success, 1 if the plan failed."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--mission", default=str(REPO / "missions" / "paper-nfz.yaml"), help="mission YAML file")
    p.add_argument("--out", default=str(REPO / "tools" / "readme_figures"), help="output folder")
    args = p.parse_args(argv)
    result = plan(load_mission(args.mission))
    if not result.solved:
        print(f"error: {result.status.value}: {result.failure_reason}", file=sys.stderr)
        return 1
    out = Path(args.out)
    for num, fig in ((1, figure_local(result)), (3, figure_clearance(result)), (5, figure_search(result))):
        path = save_figure(fig, out / f"{FIGURE_NAMES[num]}.png")
        print(path.relative_to(REPO) if path.resolve().is_relative_to(REPO) else path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
