#!/usr/bin/env bash
# The README's workspace figures: one `cdrm-cosim workspace` run per family, its map copied
# here as workspace_<robot>.png (the fractions the README quotes are printed by each run).
set -euo pipefail
cd "$(dirname "$0")"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cdrm-cosim workspace kntu --range x_G=-0.6:0.6:121 --range y_G=-0.6:0.6:121 --orientation phi_G=-0.35,0,0.35 \
    --criterion wrench-feasible --out "$out/kntu"
cdrm-cosim workspace lcdr --range x=-0.4:0.4:81 --range y=-0.4:0.4:81 --at z=-0.4 --force 10 \
    --criterion wrench-feasible --out "$out/lcdr"
cdrm-cosim workspace cdrm8 --range u1_pitch=-1:1:41 --range u2_pitch=-1:1:41 --payload 0.5 \
    --criterion static --out "$out/cdrm8"
cdrm-cosim workspace cogiro --range x=-6:6:61 --range y=-4:4:41 --at z=2 \
    --criterion wrench-feasible --out "$out/cogiro"
cp "$out/kntu/workspace_wrench-feasible.png" workspace_kntu.png
cp "$out/lcdr/workspace_wrench-feasible.png" workspace_lcdr.png
cp "$out/cdrm8/workspace_static.png" workspace_cdrm8.png
cp "$out/cogiro/workspace_wrench-feasible.png" workspace_cogiro.png
