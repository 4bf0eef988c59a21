"""NASA-TLX workload assessment (thesis 4.7.4, Fig. 4.29) of a responses CSV.

    python scripts/nasa_tlx.py --responses responses.csv [--out DIR]

Per task: mean and std over subjects of each sub-scale's raw and adjusted rating, of the raw
TLX and of the overall weighted score, beside the thesis' overall scores
(``system.online.nasa_tlx``). Writes nasa_tlx_summary.csv, nasa_tlx.md, fig_4_29.png and
run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from system.online.nasa_tlx import add_arguments, nasa_tlx


def main() -> None:
    args = add_arguments(script_parser(__doc__, "outputs/nasa_tlx", seed=None)).parse_args()
    write_outputs(args.out, nasa_tlx(args), args)


if __name__ == "__main__":
    main()
