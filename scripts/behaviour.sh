#!/usr/bin/env bash
# Regenerates docs/behaviour.md and docs/img/behaviour_*.png: every thesis scene is run with
# build/bin/shoal, and the thesis's words on it are set beside snapshots at the moments it
# describes and the metrics that bear on each sentence.
#   scripts/behaviour.sh [SHOAL_BINARY]      (default build/bin/shoal; needs gnuplot and awk)
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
shoal=${1:-$root/build/bin/shoal}
[ -x "$shoal" ] || { echo "behaviour.sh: $shoal not found; build it first (cmake --build build --target shoal)" >&2; exit 1; }
command -v gnuplot >/dev/null || { echo "behaviour.sh: gnuplot not found (scripts/install-deps.sh)" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
img=$root/docs/img
mkdir -p "$img"
md=$work/behaviour.md

run() {  # scene name: runs scenes/thesis/<name>.toml into $work/<name>
  "$shoal" run "$root/scenes/thesis/$1.toml" --out "$work/$1" --set output.plots=false >"$work/$1.log" 2>&1 ||
    { echo "behaviour.sh: shoal failed on $1: $(tail -1 "$work/$1.log")" >&2; exit 1; }
}

# metric NAME AGG scene: AGG = min | max | last | argmin | argmax | first_pos (first t where > 0)
metric() {
  awk -F, -v col="$1" -v agg="$2" 'NR==1{for(i=1;i<=NF;i++) if($i==col) c=i; if(!c) exit 2; next}
    { v=$c; t=$2; if (v=="nan") next
      if (n==0 || v+0<mn) {mn=v+0; tmn=t} if (n==0 || v+0>mx) {mx=v+0; tmx=t}
      if (fp=="" && v+0>0) fp=t; last=v; n++ }
    END { if (agg=="min") print mn; else if (agg=="max") print mx; else if (agg=="last") print last;
          else if (agg=="argmin") printf "%.1f\n", tmn; else if (agg=="argmax") printf "%.1f\n", tmx;
          else if (fp=="") print "never"; else printf "%.1f\n", fp }' \
    "$work/$3/metrics.csv"
}
# value NAME T scene: the metric at the row nearest time T
value() {
  awk -F, -v col="$1" -v T="$2" 'NR==1{for(i=1;i<=NF;i++) if($i==col) c=i; next}
    { d=$2-T; if (d<0) d=-d; if (best=="" || d<best) {best=d; v=$c} } END{print v}' "$work/$3/metrics.csv"
}
fmt() { printf "%.${2:-2}f" "$1"; }

# snapshots scene png "T1 T2 ..." "label1|label2|..." [xmin xmax ymin ymax]: panels of the fleet
# (blue foraging, orange evading, arrows along the heading), 20 s trails, predator (black square)
# with its track, food (green triangle).
snapshots() {
  local s=$1 png=$2 times=$3 labels=$4 d=$work/$1
  local n; n=$(wc -w <<<"$times")
  local cols=$(( n < 3 ? n : (n == 4 ? 2 : 3) )); local rows=$(( (n + cols - 1) / cols ))
  local fx fy; fx=$(awk -F' *= *' '/^\[food\]/{f=1} f&&/^x /{print $2+0; exit}' "$root/scenes/thesis/$s.toml")
  fy=$(awk -F' *= *' '/^\[food\]/{f=1} f&&/^y /{print $2+0; exit}' "$root/scenes/thesis/$s.toml")
  local i=0 plots=""
  for T in $times; do
    i=$((i + 1))
    awk -F, -v T="$T" 'NR>1 && $2>=T-20-1e-9 && $2<=T+1e-9 {print $3, $4, $5 > "'"$d"'/trail_'$i'.dat"}
                       NR>1 && ($2-T)^2<1e-12 {print $4, $5, cos($6), sin($6), $17 > "'"$d"'/snap_'$i'.dat"}' "$d/agents.csv"
    if [ -f "$d/predator.csv" ]; then
      awk -F, -v T="$T" 'NR>1 && $2<=T+1e-9 {print $3, $4} ' "$d/predator.csv" >"$d/ptrack_$i.dat"
      tail -1 "$d/ptrack_$i.dat" >"$d/pnow_$i.dat"
    fi
  done
  {
    echo "set terminal pngcairo size $((cols * 520)),$((rows * 480)) font 'DejaVu Sans,10'"
    echo "set output '$png'"
    echo "set multiplot layout $rows,$cols"
    echo "set size ratio -1; set grid lc rgb '#dddddd'; set key off; set xlabel 'x (m)'; set ylabel 'y (m)'"
    [ $# -ge 8 ] && echo "set xrange [$5:$6]; set yrange [$7:$8]"
    i=0
    IFS='|' read -ra L <<<"$labels"
    for T in $times; do
      i=$((i + 1))
      [ $# -ge 8 ] || {
        # frame: the agents and predator now, and the food when near
        read -r x0 x1 y0 y1 < <(cat "$d/snap_$i.dat" "$d/pnow_$i.dat" 2>/dev/null | awk -v fx="$fx" -v fy="$fy" \
          '{if(NR==1){a=b=$1;c=e=$2} if($1<a)a=$1; if($1>b)b=$1; if($2<c)c=$2; if($2>e)e=$2}
           END{ if ((fx-a)^2+(fy-c)^2 < 35^2 || (fx-b)^2+(fy-e)^2 < 35^2) { if(fx<a)a=fx; if(fx>b)b=fx; if(fy<c)c=fy; if(fy>e)e=fy }
                w=b-a; h=e-c; m=(w>h?w:h)*0.12+6; print a-m, b+m, c-m, e+m }')
        echo "set xrange [$x0:$x1]; set yrange [$y0:$y1]"
      }
      echo "set title \"${L[$((i - 1))]}\" noenhanced"
      local p="plot '$d/trail_$i.dat' using 2:3 with dots lc rgb '#9bbbe0'"
      p+=", '$d/snap_$i.dat' using 1:(\$5==0?\$2:1/0):(\$3*1.6):(\$4*1.6) with vectors head size 0.9,25 filled lc rgb '#1f6fc4' lw 1.4"
      p+=", '$d/snap_$i.dat' using 1:(\$5==1?\$2:1/0):(\$3*1.6):(\$4*1.6) with vectors head size 0.9,25 filled lc rgb '#f08a00' lw 1.8"
      [ -f "$d/ptrack_$i.dat" ] && p+=", '$d/ptrack_$i.dat' using 1:2 with lines lc rgb '#444444' dt 2, '$d/pnow_$i.dat' using 1:2 with points pt 4 ps 2.2 lw 2 lc rgb 'black'"
      p+=", '-' using 1:2 with points pt 9 ps 2 lc rgb '#2a9d3c'"
      echo "$p"
      echo "$fx $fy"
      echo "e"
    done
    echo "unset multiplot"
  } >"$d/snap.gp"
  gnuplot "$d/snap.gp"
}

# metrics_plot scene png: the metrics over time that the sentences bear on.
metrics_plot() {
  local s=$1 png=$2 d=$work/$1
  cat >"$d/metrics.gp" <<EOF
set terminal pngcairo size 1300,720 font 'DejaVu Sans,10'
set output '$png'
set datafile separator ','
set key autotitle columnhead
set multiplot layout 2,2
set grid lc rgb '#dddddd'
set xlabel 't (s)'
set title 'closest pair (m); dashed: 1 m'
set yrange [0:*]
plot '$d/metrics.csv' using 2:5 with lines lw 1.5 lc rgb '#1f6fc4' title 'min pair distance', 1 with lines dt 2 lc rgb 'red' notitle
set yrange [*:*]
set title 'agents evading, fragments (components of the range-R graph), captures'
plot '$d/metrics.csv' using 2:12 with lines lw 1.5 lc rgb '#f08a00' title 'evading', '' using 2:9 with lines lw 1.5 lc rgb '#444444' title 'components', '' using 2:15 with steps lc rgb 'red' title 'captures'
set title 'fraction of agents within 20 m of the food'
set yrange [0:1.05]
plot '$d/metrics.csv' using 2:4 with lines lw 1.5 lc rgb '#2a9d3c' title 'reach fraction'
set title 'spacing: mean | |x_l - x_k| - r | (m) and fraction of neighbour pairs within r +- eps (4.16)'
set yrange [*:*]
set y2range [0:1]
set y2tics
plot '$d/metrics.csv' using 2:7 with lines lw 1.5 lc rgb '#1f6fc4' title 'spacing error (m)', '' using 2:8 axes x1y2 with lines lw 1.5 lc rgb '#9467bd' title 'in band (right axis)'
unset multiplot
EOF
  gnuplot "$d/metrics.gp"
}

# single-UAV figure (Fig. 6.1 and 6.3-6.5): path, reference line, predator track; errors.
single_plot() {
  local s=$1 png=$2 d=$work/$1
  awk -F, 'NR>1 && $2<=12 {print $4, $5, $9, $10}' "$d/agents.csv" >"$d/path.dat"
  awk -F, 'NR>1 && $2<=12 {print $3, $4}' "$d/predator.csv" >"$d/pred.dat"
  cat >"$d/single.gp" <<EOF
set terminal pngcairo size 1300,520 font 'DejaVu Sans,10'
set output '$png'
set multiplot layout 1,2
set grid lc rgb '#dddddd'
set title 'first 12 s: UAV (blue), its straight evasion reference (dashed), predator (black, square = start)'
set size ratio -1
set xlabel 'x (m)'; set ylabel 'y (m)'
set key top left
plot '$d/path.dat' using 3:4 with lines dt 2 lw 1.5 lc rgb '#888888' title 'reference', \
     '$d/path.dat' using 1:2 with lines lw 2 lc rgb '#1f6fc4' title 'UAV', \
     '$d/pred.dat' using 1:2 with lines lw 1.5 lc rgb 'black' title 'predator', \
     '$d/pred.dat' every ::0::0 using 1:2 with points pt 5 ps 1.6 lc rgb 'black' notitle, \
     '$d/path.dat' every ::0::0 using 1:2 with points pt 7 ps 1.4 lc rgb '#1f6fc4' notitle
set size noratio
set title 'tracking errors (5.15), log scale'
set xlabel 't (s)'; set ylabel '|error|'
set logscale y
set format y '10^{%T}'
set yrange [1e-8:10]
set datafile separator ','
plot '$d/agents.csv' using 2:(abs(\$14)) with lines lw 1.5 title '|ζx| (m)' noenhanced, '' using 2:(abs(\$15)) with lines lw 1.5 title '|ζy| (m)' noenhanced, '' using 2:(abs(\$16)) with lines lw 1.5 title '|ζθ| (rad)' noenhanced, 1e-3 with lines dt 2 lc rgb 'red' title '10^{-3}'
unset multiplot
EOF
  gnuplot "$d/single.gp"
}

nearest_step_time() { awk -v t="$1" 'BEGIN{printf "%.1f", int(t/0.3+0.5)*0.3}'; }

# ---------------------------------------------------------------------------------------------
cat >"$md" <<'EOF'
# Behaviour: the thesis's words beside shoal's figures

Generated by `scripts/behaviour.sh` (runs `build/bin/shoal` on every scene of `scenes/thesis/`
with its defaults, seed 1, and draws the figures with gnuplot); do not edit by hand. The thesis's
own figures did not survive its text export, so each scene quotes the sentences that describe
them and shows shoal's snapshots at the moments they name, with the metrics (from `metrics.csv`)
that bear on each sentence. The readings behind these runs are in `docs/model-readings.md`; the
tests in `tests/test_sim_fleet.cpp` check the same properties over seeds 1-8.

Legend of the snapshots: blue arrows foraging agents, orange arrows evading agents (along their
heading), light blue dots their last 20 s, black square the predator with its track (dashed),
green triangle the food.
EOF

# --- s6.1 ---------------------------------------------------------------------------------------
{
  echo
  echo "## s6.1 Single UAV tracking (single_q1 ... single_q4)"
  echo
  echo "> \"With the desired orientation in the first quadrant, the figure below shows the UAV evading an"
  echo "> approaching predator.\" (Fig. 6.1) \"The tracking error states ζx, ζy and ζθ are seen to"
  echo "> asymptotically approach zero\" (Fig. 6.3-6.5)."
  echo
  echo "The predator of each scene starts 11.18 m from the UAV (inside r_p = 12 m) on a heading for which"
  echo "the side rule gives the scene's reference heading; without navigation it only flies past at"
  echo "1.5 m/s. The UAV tracks its line with the backstepping law (5.12), k = (1, 20, 90)."
  echo
  echo "| case | reference θ_d | predator start, heading | closest predator (m) | \\|ζx\\|, \\|ζy\\|, \\|ζθ\\| at 40 s | figure |"
  echo "|---|---|---|---|---|---|"
} >>"$md"
for q in q1 q2 q3 q4; do
  s=single_$q
  run "$s"
  single_plot "$s" "$img/behaviour_$s.png"
  ref=$(awk -F' *= *' '/^ref_theta_deg/{print $2+0}' "$root/scenes/thesis/$s.toml")
  pstart=$(awk -F' *= *' '/^\[predator\]/{f=1} f&&/^x /{x=$2+0} f&&/^y /{y=$2+0} f&&/^theta_deg/{print "(" x ", " y "), " $2+0 " deg"; exit}' "$root/scenes/thesis/$s.toml")
  errs=$(awk -F, 'NR>1 && ($2-40)^2<1e-4 {printf "%.1e, %.1e, %.1e", ($14<0?-$14:$14), ($15<0?-$15:$15), ($16<0?-$16:$16); exit}' "$work/$s/agents.csv")
  echo "| ${q^^} | $ref deg | $pstart | $(fmt "$(metric min_predator_dist min "$s")") | $errs | [png](img/behaviour_$s.png) |" >>"$md"
done
echo >>"$md"
echo "![single_q1](img/behaviour_single_q1.png)" >>"$md"

# --- s6.2 ---------------------------------------------------------------------------------------
s=two_uav
run $s
t_end=$(metric t last $s)
# e1: UAV 1 of the thesis (id 1, the one chased) enters evasion; e0: UAV 2 (id 0)
read -r e0 e1 < <(awk -F, 'NR>1 && $17==1 && !seen[$3]++ {t[$3]=$2} END{printf "%.1f %.1f\n", t[0], t[1]}' "$work/$s/agents.csv")
t_left=$(awk -F, 'NR>1 {if(m[$3]==1 && $17==0 && !l[$3]++ && $3==0) printf "%.1f\n", $2; m[$3]=$17}' "$work/$s/agents.csv" | head -1)
snapshots $s "$img/behaviour_two_uav.png" "$e1 $e0 60 $t_end" \
  "t = $e1 s: UAV 1 (id 1) evades|t = $e0 s: UAV 2 (id 0) evades|t = 60 s: UAV 2 re-tracks the target|t = $t_end s: UAV 1 still chased" -10 70 -25 70
read -r x0 y0 m0 x1 y1 m1 < <(awk -F, 'NR>1{x[$3]=$4;y[$3]=$5;m[$3]=$17} END{print x[0],y[0],m[0],x[1],y[1],m[1]}' "$work/$s/agents.csv")
d0=$(awk -v x="$x0" -v y="$y0" 'BEGIN{printf "%.2f", sqrt((x-60)^2+(y-60)^2)}')
d1=$(awk -v x="$x1" -v y="$y1" 'BEGIN{printf "%.1f", sqrt((x-60)^2+(y-60)^2)}')
mode() { [ "$1" = 1 ] && echo evading || echo foraging; }
cat >>"$md" <<EOF

## s6.2 Two UAVs foraging and evading (two_uav, Fig. 6.29)

> "The adversary UAV approaches the foraging UAVs and causes them to evade at different
> orientations. The enemy decides to attack UAV 1, causing UAV 1 to continue evading. UAV 2 on
> the other hand is out of danger, thus it re-tracks the target and focuses on approaching the
> target."

![two_uav](img/behaviour_two_uav.png)

| sentence | shoal (seed 1) |
|---|---|
| "causes them to evade at different orientations" | UAV 1 (id 1) enters evasion at $e1 s, UAV 2 (id 0) at $e0 s, on different headings (the predator turned in between) |
| "causing UAV 1 to continue evading" | at $t_end s UAV 1 is $(mode "$m1"), $d1 m from the target; captures $(metric captures last $s) (the predator stays on it) |
| "UAV 2 ... re-tracks the target" | UAV 2 leaves evasion at ${t_left:-never} s and ends $d0 m from the target, $(mode "$m0") |
EOF

# --- s6.3.1 -------------------------------------------------------------------------------------
s=forage_49
run $s
t_end=$(metric t last $s)
t90=$(awk -F, 'NR>1 && $4>=0.9 {printf "%.1f\n", $2; exit}' "$work/$s/metrics.csv")
snapshots $s "$img/behaviour_forage_49.png" "0 30 90 $t_end" \
  "Fig. 6.30, t = 0 s: the fleet initialised|Fig. 6.31, t = 30 s: advancing|Fig. 6.32, t = 90 s: self-organised|Fig. 6.33, t = $t_end s: at the target"
metrics_plot $s "$img/behaviour_forage_49_metrics.png"
cat >>"$md" <<EOF

## s6.3.1 Foraging only (forage_49, Fig. 6.30-6.33)

> "The fleet of UAVs are initialized, all 49 in number." "The UAVs are seen advancing towards the
> target." "The fleet self-organize themselves using the fish-prey algorithm. It is seen that they
> maintain a safe distance from each other, while moving coherently." "This last figure shows the
> fleet of UAVs in a well organized formation."

![forage_49](img/behaviour_forage_49.png)
![forage_49 metrics](img/behaviour_forage_49_metrics.png)

| sentence | metric | shoal (seed 1) |
|---|---|---|
| "advancing towards the target" | first time 90% are within 20 m of the food | ${t90:-never} s |
| "maintain a safe distance from each other" | closest pair over the run | $(fmt "$(metric min_pair_dist min $s)") m at $(metric min_pair_dist argmin $s) s; pairs under 1 m at any step: $(metric close_pairs max $s) |
| "while moving coherently" | components of the range-R graph (max over the run) | $(metric components max $s) |
| "a well organized formation" | at $t_end s: spacing error, pairs within r ± ε (ε = 0.4 m) | $(fmt "$(metric spacing_error last $s)") m, $(fmt "$(metric spacing_in_band last $s)") |
EOF

# --- s6.3.2 -------------------------------------------------------------------------------------
fleet_predator() {  # scene title quote-file figs
  local s=$1 title=$2 quote=$3 figs=$4
  run "$s"
  local t_end t_det t_frag t_max_ev t_reg
  t_end=$(metric t last "$s")
  t_det=$(metric evade first_pos "$s")
  t_max_ev=$(metric evade argmax "$s")
  t_frag=$(metric components argmax "$s")
  # regrouping begins: first time after the most fragmented moment that the components fall
  t_reg=$(awk -F, -v t0="$t_frag" -v mx="$(metric components max "$s")" \
    'NR>1 && $2>t0+1e-9 && $9<mx {printf "%.1f\n", $2; exit}' "$work/$s/metrics.csv")
  t_reg=${t_reg:-$t_end}
  local t_mid; t_mid=$(nearest_step_time "$(awk -v a="$t_reg" -v b="$t_end" 'BEGIN{print (a+b)/2}')")
  IFS='|' read -ra F <<<"$figs"
  local t_app; t_app=$(nearest_step_time "$(awk -v t="$t_det" 'BEGIN{print (t > 6 ? t - 6 : 0)}')")
  # the moments in time order, the thesis's figure numbers following that order
  local moments
  moments=$(printf '%s\n' "$t_app|the predator approaches" "$t_det|first agent evades" "$t_max_ev|most agents evading" \
    "$t_frag|most fragmented" "$t_reg|regrouping begins" "$t_end|one pursued, the rest at the food" | sort -t'|' -k1,1g)
  local times="" labels="" k=0
  while IFS='|' read -r t l; do
    times+="$t "
    labels+="${F[$k]}, t = $t s: $l|"
    k=$((k + 1))
  done <<<"$moments"
  snapshots "$s" "$img/behaviour_$s.png" "$times" "${labels%|}"
  metrics_plot "$s" "$img/behaviour_${s}_metrics.png"
  local ev_end; ev_end=$(metric evade last "$s")
  {
    echo
    echo "## $title"
    echo
    cat "$quote"
    echo
    echo "![$s](img/behaviour_$s.png)"
    echo "![$s metrics](img/behaviour_${s}_metrics.png)"
    echo
    echo "| sentence | metric | shoal (seed 1) |"
    echo "|---|---|---|"
    echo "| \"begin to evade\" | first agent evading; most at once | $t_det s; $(metric evade max "$s") agents at $t_max_ev s |"
    echo "| \"spread out and also avoid collision\" | closest pair over the run; steps with a pair under 1 m | $(fmt "$(metric min_pair_dist min "$s")") m at $(metric min_pair_dist argmin "$s") s; $(awk -F, 'NR>1 && $6>0 {n++} END{print n+0}' "$work/$s/metrics.csv") |"
    echo "| \"the fleet becomes fragmented\" | most components of the range-R graph | $(metric components max "$s") at $t_frag s |"
    echo "| \"they begin to regroup\" | components after the attack | $(value components "$t_reg" "$s") at $t_reg s, $(metric components last "$s") at $t_end s (the pursued agent is one of them) |"
    echo "| \"pursuit of only one UAV\" | agents evading at $t_end s; captures (counted once, agents within 1 m) | $ev_end; $(metric captures last "$s") |"
    echo "| \"the others ... are approaching the food\" | fraction within 20 m of the food at $t_end s | $(fmt "$(metric reach_fraction last "$s")" 3) |"
  } >>"$md"
}

cat >"$work/q1.quote" <<'EOF'
> "The adversary UAV approaches the fleet, locating the closest UAV of fleet. In the fig.(6.35) the
> UAVs detect the presence of the enemy and begin to evade. [They] spread out and also avoid
> collision during the process. In fig.(6.39) the fleet becomes fragmented to ensure that it is
> away from the enemy UAV. As some UAVs become detached from the fleet (fig.(6.40)), once they are
> away from danger they begin to regroup and move in coherent motion as seen in figures (6.41) and
> (6.42). Finally the last shows the enemy UAV on the pursuit of only one UAV while the others in
> the fleet have successfully evaded and are approaching the food."
EOF
fleet_predator predator_q1_49 "s6.3.2 Foraging and evasion, predator from the first quadrant (predator_q1_49, Fig. 6.34-6.43)" \
  "$work/q1.quote" "Fig. 6.34|Fig. 6.35|Fig. 6.37|Fig. 6.39|Fig. 6.41|Fig. 6.43"

cat >"$work/q3.quote" <<'EOF'
> "The enemy UAV approaches the fleet from the opposite direction of the fleet. In fig.(6.46) the
> fleet begin to evade the enemy after sensing it within their communications radius. Once again,
> the UAVs spread out by tracking straight lines tangential to the direction of the approaching
> UAV. By doing this, the UAVs evade as seen in fig.(6.48). One of the UAVs in the fleet however,
> becomes fragmented from the formation while the others maintain their cohesion and adaptability
> in the process of evasion. The spread out UAVs are seen to reunite in fig.(6.51) with the
> detached UAV approaching the fleet to ensure coherence."
EOF
fleet_predator predator_q3_49 "s6.3.2 Foraging and evasion, predator from the third quadrant (predator_q3_49, Fig. 6.44-6.51)" \
  "$work/q3.quote" "Fig. 6.45|Fig. 6.46|Fig. 6.47|Fig. 6.48|Fig. 6.50|Fig. 6.51"

cat >>"$md" <<'EOF'

## Where shoal differs from the words

- s6.3.2, third quadrant: the thesis has the detached UAV "approaching the fleet" at the end; in
  shoal the one agent the predator pursues stays detached to the end of the run (the predator,
  faster at c = 1.5, stays on it), and the rest reach the food as one group.
- s6.2: the two UAVs evade on different headings (they enter at different times), not on exactly
  opposite sides.
EOF

mv "$md" "$root/docs/behaviour.md"
echo "behaviour.sh: wrote docs/behaviour.md and $(ls "$img"/behaviour_*.png | wc -l) figures in docs/img/"
