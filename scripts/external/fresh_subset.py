#!/usr/bin/env python3
"""The grasps of an external validation set whose drapes are its own: `make_testset.py
--reuse-drapes` copies the test set's label-grasp drapes (captured anew), so a choice made on
those grasps would be made on the test set's garments. This writes DST with the random-point
grasps alone (their drapes were made for the validation set): a filtered `truth.json` and
symbolic links to SRC's frame directories and garments.

    python3 scripts/external/fresh_subset.py out/ext2/val-s11 out/ext2/val-s11-fresh
"""

import json
import os
import sys


def main(src: str, dst: str) -> None:
    with open(os.path.join(src, "truth.json")) as f:
        truth = json.load(f)
    keep = [g for g in truth["grasps"] if "label" not in g]
    if not keep:
        sys.exit(f"{src}/truth.json has no random-point grasp")
    os.makedirs(dst, exist_ok=True)
    for name in {"garments", *(g["frames"].rstrip("/") for g in keep)}:
        link = os.path.join(dst, name)
        if not os.path.lexists(link):
            os.symlink(os.path.abspath(os.path.join(src, name)), link)
    tmp = os.path.join(dst, ".truth.json.partial")
    with open(tmp, "w") as f:
        json.dump({**truth, "grasps": keep}, f, indent=1)
    os.replace(tmp, os.path.join(dst, "truth.json"))
    print(f"{len(keep)} of {len(truth['grasps'])} grasps (random points, own drapes) into {dst}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
