#!/usr/bin/env bash
# The default model's last two stages and its learned fusion, from its Bandai-Namco-only third
# stage, with CMU's dance and karate (cmu-dance-fight) held out of training and fusion for
# validation. Run from the repository root with ../shared/data (or shared/data) at hand; about
# 100 minutes on a 2-core CPU. Add --resume to a train line to continue an interrupted run.
# The stages before (commits up to b44da48) are logged in reports/runs/default-base,
# default-stage2 and default-stage3; these two in reports/runs/default-heldout-multi and default-heldout.
set -euo pipefail
mkdir -p runs
git show b44da48:src/rootmotion/pretrained/default.pt > runs/default-stage3.pt
rootmotion train --config configs/default-multi.toml --out runs/default-multi   # stage 4
rootmotion train --config configs/default.toml --out runs/default                # stage 5
# the fusion on the smaller captured sets only: on Bandai-Namco, most of its training, the network is nearly exact and a
# fusion fitted there trusts it where it should not (docs/measurements.md, "Where the fusion is fitted")
rootmotion fit-blend runs/default/best.pt --data hdm05 cmu-salsa
rootmotion fit-contacts runs/default/best.pt --data bandai-namco hdm05 cmu-salsa            # for --unfamiliar
rootmotion fit-blend runs/default/best.pt --unfamiliar --network-error 1.0 --data bandai-namco hdm05 cmu-salsa
ship() { python -m rootmotion.pretrained.ship runs/default --name default --data bandai-namco hdm05 cmu-salsa cmu "$@"; }
ship
rootmotion generalisation default --compare open=open --out reports/generalisation.md
ship --weights src/rootmotion/pretrained/default.pt --generalisation reports/generalisation.md
