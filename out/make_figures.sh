#!/usr/bin/env bash
# Regenerates the figures and JSON of global controllability in this folder.
# Usage: out/make_figures.sh [path/to/gridmap]   (default: target/release/gridmap)
set -euo pipefail
cd "$(dirname "$0")"
B=${1:-../target/release/gridmap}

# fig:pattern:k3 — the Gorkov potential of mode 3.
$B potential --mode 3 -o potential_k3.png
# fig:example_cvxhull — a state that modes 1..3 cannot steer and modes 1..4 can.
$B hull --at 305um,120um --modes 3,4 -o hull_modes3_4.png
$B hull --at 305um,120um --modes 3,4 --json > hull_modes3_4.json
# fig:u1,N3 — u = 1 from E3(1,1) passes R3(1,2) between 9.3 s and 37.3 s: left alone it goes
# to E1(1,1); switched to 3 at 20 s it ends at E3(1,2). u = 2 from E6(3,3) passes R6(3,2).
$B trajectory --draw-modes 6 \
  --from 1/6,1/6 --schedule 1:until-settled \
  --from 1/6,1/6 --schedule 1:20s,3:until-settled \
  --from 5/12,5/12 --schedule 2:until-settled \
  --through 6 -o trajectory_u1_N3.png --csv trajectory_u1_N3.csv > trajectory_u1_N3.txt
# fig:steady_switch — E3(1,3) and E2(1,2) reach each other by u = 2 and u = 3.
$B trajectory --from 1/6,5/6 --schedule 2:until-settled,3:until-settled \
  -o trajectory_steady_switch.png > trajectory_steady_switch.txt
# fig:noDiag and fig:with-diag N9, and the switching edges beyond the paper.
for n in 6 8 9 12; do
  $B graph --modes $n -o graph_N${n}.png > graph_N${n}.txt
  $B graph --modes $n --switching -o graph_N${n}_switching.png > graph_N${n}_switching.txt
  $B graph --modes $n --paper-edges -o graph_N${n}_paper.png > graph_N${n}_paper.txt
done
R=(--region triangle --region quarter --region diagonal --region x1-half --region x2-half)
$B graph --modes 9 "${R[@]}" --json > graph_N9.json
$B graph --modes 9 --paper-edges "${R[@]}" --json > graph_N9_paper.json
$B graph --modes 9 --switching "${R[@]}" --json > graph_N9_switching.json
$B graph --modes 9 --particles 3 --switching --region diagonal --region x3-half > graph_N9_3particles_switching.txt
# Beyond the paper: a shortest-time plan over G_9 with switching edges, and one refused
# across x2 = 1/2.
$B plan --from 'E3(1,1)' --to 'E6(3,2)' --switching -o plan_N9_switching.png --csv plan_N9_switching.csv > plan_N9_switching.txt
$B plan --from 'E3(1,1)' --to 'E6(3,2)' --switching --json > plan_N9_switching.json
$B plan --from 'E3(1,1)' --to 'E6(3,5)' --switching 2> plan_N9_refused.txt || true
# Beyond the paper: control authority for N = 5.
$B authority --modes 5 -o authority_N5.png
$B authority --modes 5 --json > authority_N5.json
