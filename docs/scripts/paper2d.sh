#!/usr/bin/env bash
# Reproduces the paper's 2D results (docs/paper-2d.md) with the real CLI.
#   docs/scripts/paper2d.sh [WALLFLOW_BINARY]      (default: build/bin/wallflow)
# Writes runs under runs/paper2d/ and copies the pictures to docs/img/.
# The long runs (Fig 6: 1 h, Fig 7: 12 h and the seed sweep) run at low
# priority; SWEEP_SEEDS (default 20) and SWEEP_DURATION (default 12h) size the sweep.
set -euo pipefail
cd "$(dirname "$0")/../.."
W=${1:-build/bin/wallflow}
R=runs/paper2d
IMG=docs/img
mkdir -p "$R" "$IMG"
run() { echo "+ wallflow $*" >&2; nice -n 10 "$W" "$@"; }

# Fig 2: q(theta) for theta_r = 3pi/2 and theta_r = 0 (full flow, 80 bearings).
rm -rf "$R/fig2_3pi2" "$R/fig2_0"
run qcurve --theta-r 3pi/2 --out "$R/fig2_3pi2" | tee "$R/fig2_3pi2.txt"
run qcurve --theta-r 0 --out "$R/fig2_0" | tee "$R/fig2_0.txt"
cp "$R/fig2_3pi2/qcurve.png" "$IMG/fig2_qcurve_3pi2.png"
cp "$R/fig2_0/qcurve.png" "$IMG/fig2_qcurve_0.png"

# Fig 4: theta_r = 0 with full flow and partial masks. Section 3 uses only the
# bearings where flow is present both at beta and beta + pi/2 (after the
# antipodal extension), so each mask is given in pairs a quarter turn apart.
rm -rf "$R/fig4_full" "$R/fig4_a" "$R/fig4_b" "$R/fig4_c"
M_A=0:40deg,100:130deg
M_B=20:70deg,110:160deg
M_C=30:45deg,120:135deg
run qcurve --theta-r 0 --out "$R/fig4_full" \
  --overlay-mask "$M_A" --overlay-mask "$M_B" --overlay-mask "$M_C" | tee "$R/fig4_full.txt"
run qcurve --theta-r 0 --mask "$M_A" --out "$R/fig4_a" | tee "$R/fig4_a.txt"
run qcurve --theta-r 0 --mask "$M_B" --out "$R/fig4_b" | tee "$R/fig4_b.txt"
run qcurve --theta-r 0 --mask "$M_C" --out "$R/fig4_c" | tee "$R/fig4_c.txt"
cp "$R/fig4_full/qcurve.png" "$IMG/fig4_qcurve_masks.png"
cp "$R/fig4_a/qcurve.png" "$IMG/fig4_qcurve_mask_a.png"

# Fig 5: no distance regulation in the corner room (10 simulated minutes).
rm -rf "$R/fig5"
run sim --sensor ideal --world corner_room --no-distance-control --duration 10min --out "$R/fig5" --no-progress
cp "$R/fig5/map.png" "$IMG/fig5_map.png"
cp "$R/fig5/clearance.png" "$IMG/fig5_clearance.png"
# The same with regulation, 10 minutes, for the side-by-side.
rm -rf "$R/fig5_reg"
run sim --sensor ideal --world corner_room --duration 10min --out "$R/fig5_reg" --no-progress
cp "$R/fig5_reg/map.png" "$IMG/fig5_map_regulated.png"

# Fig 6: one simulated hour with distance regulation.
rm -rf "$R/fig6"
run sim --sensor ideal --world corner_room --duration 1h --out "$R/fig6" --no-progress --log-every 20
cp "$R/fig6/map.png" "$IMG/fig6_map.png"
cp "$R/fig6/clearance.png" "$IMG/fig6_clearance.png"

# Fig 7: twelve simulated hours with Gaussian flow noise of 11.6 % of the mean |flow|.
rm -rf "$R/fig7"
run sim --sensor ideal --world corner_room --duration 12h --flow-noise-rel 0.116 --out "$R/fig7" \
  --no-progress --log-every 200
cp "$R/fig7/map.png" "$IMG/fig7_map.png"
cp "$R/fig7/clearance.png" "$IMG/fig7_clearance.png"

# Fig 7 seed sweep (its own script so that it can run alone, in the background).
docs/scripts/paper2d_sweep.sh "$W"
