#!/usr/bin/env bash
# The open model (`--model open`) from nothing, on data whose terms allow commercial use:
# its procedural clips, the network, its learned fusion, shipping it with its card, and the
# generalisation report that measures it beside the default. Run from the repository root
# with ../shared/data (or shared/data) at hand; about three hours on a 2-core CPU.
# Add --resume to the train line to continue an interrupted run.
set -euo pipefail
rootmotion generate set -o runs/procedural --clips 240 --seed 0
rootmotion generate set -o runs/procedural-back --clips 80 --seed 1 --kinds walk-back
rootmotion train --config configs/open.toml --out runs/open                # stage 1, from random initialisation
rootmotion train --config configs/open-finetune.toml --out runs/open2      # stage 2: continued, backward walks added
# the fusion on the captured sets only: on its procedural clips the network is nearly exact, and a fusion fitted there trusts it
rootmotion fit-blend runs/open2/best.pt --data hdm05 cmu-train
# its travel calibrated on validation capture: CMU's walks and runs (a studio it never saw, where it travels short) and HDM05's
# actor mm (a studio it saw, where it does not)
rootmotion fit-travel runs/open2/best.pt --data cmu hdm05
# contacts from the feet alone and their fusion, for clips whose feet show contacts the network misses (--unfamiliar)
rootmotion fit-contacts runs/open2/best.pt --data hdm05 cmu-train
rootmotion fit-blend runs/open2/best.pt --unfamiliar --network-error 1.0 --data hdm05 cmu-train
ship() { python -m rootmotion.pretrained.ship runs/open2 --name open --data runs/procedural runs/procedural-back hdm05 cmu-train cmu \
    --test-data bandai-namco --floor-from hdm05 cmu-train "$@"; }
ship  # the floor of the captured sets (procedural toes stand on the floor itself)
rootmotion generalisation default --compare open=open --out reports/generalisation.md
ship --weights src/rootmotion/pretrained/open.pt --generalisation reports/generalisation.md
