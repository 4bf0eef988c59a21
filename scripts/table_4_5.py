"""Table 4.5 (thesis 4.7.3): grasp prediction and execution with the simulated IRB 120.

    python scripts/table_4_5.py [--trials 25] [--draw 10] [--seed 0] [--classes ...]
        [--layouts single multi-overlapping] [--detector maskrcnn.pt]
        [--oognet oognet.torchscript.pt] [--frcnn detector.pt --grconvnet grconvnet.pt]
        [--strips DIR] [--out DIR]

Rows: the ground-truth rectangle, OOGNet, Faster R-CNN + GR-ConvNet, each with the Mask
R-CNN's masks and with simulator truth; rows whose checkpoints are not given are skipped
with the reason printed (``system.grasping.table_4_5``). Writes table_4_5.csv,
table_4_5_thesis.csv, table_4_5.md and run.json into --out.
"""

from __future__ import annotations

from bcirun.cli import script_parser, write_outputs
from system.grasping.table_4_5 import add_arguments, table_4_5


def main() -> None:
    args = add_arguments(script_parser(__doc__, "outputs/robot/table_4_5")).parse_args()
    write_outputs(args.out, table_4_5(args), args)


if __name__ == "__main__":
    main()
