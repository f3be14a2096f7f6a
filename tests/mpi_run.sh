#!/usr/bin/env bash
# One run split over MPI ranks (mpi/): agents.csv, metrics.csv and predator.csv byte-identical to
# the run without MPI, for several rank counts, with the halo and migration edge cases, and a
# checkpoint from -np 2 resumed with -np 3 and without MPI.
# usage: mpi_run.sh CASE SHOAL MPIEXEC SCENES WORK   (CASE: two_uav, predator, fleet, checkpoint, scenes, killed)
# Exit 77 (ctest: skipped) when shoal is built without MPI (MPIEXEC empty).
set -u
case_name=$1 shoal=$2 mpiexec=$3 scenes=$4 work=$5
if [[ -z "$mpiexec" ]]; then
  echo "shoal is built without MPI (install libopenmpi-dev and reconfigure): skipped"
  exit 77
fi
export OMP_NUM_THREADS=1 SHOAL_MPI_STATS=1
dir="$work/mpi_run_$case_name"
rm -rf "$dir" && mkdir -p "$dir"
mpirun() { timeout 600 "$mpiexec" --oversubscribe --allow-run-as-root -np "$@"; }
fail=0
same() {  # same BASE OTHER: the three files byte for byte
  for f in agents.csv metrics.csv predator.csv; do
    if [[ -e "$1/$f" || -e "$2/$f" ]]; then
      if cmp -s "$1/$f" "$2/$f"; then echo "ok: $2/$f"; else echo "FAIL: $2/$f differs from $1/$f"; fail=1; fi
    fi
  done
  [[ -e "$1/metrics.csv" ]] || { echo "FAIL: $1/metrics.csv missing"; fail=1; }
}
stat_of() {  # stat_of LOG RANK FIELD-REGEX: the number before the field on rank RANK's stats line
  grep "mpi stats: rank $2:" "$1" | sed -E "s/.* ([0-9.]+) $3.*/\1/"
}
run_base() { "$shoal" run "$@" --no-plots --quiet > /dev/null || { echo "FAIL: base run"; exit 1; }; }
run_np() {  # run_np NP OUT LOG ARGS...
  local np=$1 out=$2 log=$3; shift 3
  mpirun "$np" "$shoal" run "$@" --out "$out" --no-plots --quiet > "$log" 2>&1 || { echo "FAIL: -np $np"; cat "$log"; fail=1; }
}

case "$case_name" in
  two_uav)
    s="$scenes/thesis/two_uav.toml"
    run_base "$s" --out "$dir/base"
    for np in 1 2 3 4; do run_np $np "$dir/np$np" "$dir/np$np.log" "$s"; same "$dir/base" "$dir/np$np"; done
    # Both agents start at x = 0: the cut sits exactly on them (owned by the rank above it), so
    # under -np 2 rank 0 is empty, and under -np 3 both live in rank 2 (two empty domains).
    for r in 0 1; do
      [[ "$(stat_of "$dir/np3.log" $r 'owned')" == 0 ]] || { echo "FAIL: -np 3 rank $r is not empty"; fail=1; }
    done
    [[ "$(stat_of "$dir/np3.log" 2 'owned')" == 2 ]] || { echo "FAIL: -np 3 rank 2 does not hold both agents"; fail=1; }
    [[ "$(stat_of "$dir/np2.log" 0 'owned')" == 0 ]] || { echo "FAIL: -np 2 rank 0 is not empty"; fail=1; }
    ;;
  predator)
    s="$scenes/thesis/predator_q1_49.toml"
    run_base "$s" --set scene.duration=90 --out "$dir/base"
    for np in 2 3 4; do run_np $np "$dir/np$np" "$dir/np$np.log" "$s" --set scene.duration=90; same "$dir/base" "$dir/np$np"; done
    # Captures: each rank counts and removes only the agents it owns, the counts are summed. A
    # radius of 6 m takes about half of predator_q3_49's fleet in 150 s (none of the base run's).
    s="$scenes/thesis/predator_q3_49.toml"
    cap=(--set scene.duration=150 --set predator.remove_captured=true --set predator.capture_radius=6.0)
    run_base "$s" "${cap[@]}" --out "$dir/cap-base"
    caught=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == "captures") c = i } END { print (c ? $c : "none") }' \
      "$dir/cap-base/metrics.csv")
    echo "captures in 150 s: $caught"
    [[ "$caught" =~ ^[0-9]+$ && "$caught" -gt 0 ]] || { echo "FAIL: no captures to compare"; fail=1; }
    for np in 2 3; do run_np $np "$dir/cap-np$np" "$dir/cap-np$np.log" "$s" "${cap[@]}"; same "$dir/cap-base" "$dir/cap-np$np"; done
    ;;
  fleet)
    # A short fleet_10k with per-agent output: agents cross the strips' borders (counted), and
    # under -np 3 the cuts move every step (SHOAL_MPI_REBALANCE=always): the bits do not change.
    s="$scenes/scale/fleet_10k.toml"
    set_args=(--set scene.duration=9 --set output.agents=true --set metrics.every=1 --set output.every=30)
    run_base "$s" "${set_args[@]}" --out "$dir/base"
    run_np 2 "$dir/np2" "$dir/np2.log" "$s" "${set_args[@]}"
    same "$dir/base" "$dir/np2"
    SHOAL_MPI_REBALANCE=always run_np 3 "$dir/np3" "$dir/np3.log" "$s" "${set_args[@]}"
    same "$dir/base" "$dir/np3"
    migrated=$(stat_of "$dir/np2.log" 0 'agents migrated'; stat_of "$dir/np2.log" 1 'agents migrated')
    total=0; for m in $migrated; do total=$((total + ${m%.*})); done
    echo "agents migrated across the border under -np 2: $total"
    [[ $total -gt 0 ]] || { echo "FAIL: no agent crossed a border"; fail=1; }
    [[ "$(stat_of "$dir/np3.log" 0 'rebalances')" != 0 ]] || { echo "FAIL: -np 3 never rebalanced"; fail=1; }
    ;;
  checkpoint)
    # -np 2 interrupted by SIGINT (mpirun passes SIGTERM to rank 0, which checkpoints), resumed
    # with -np 3 and without MPI: both equal the uninterrupted run.
    # 6000 s (20000 steps, a few seconds under MPI): long enough that the SIGINT, forwarded by
    # mpirun, lands before the end on a fast or idle machine (300 s once ended first, in 0.8 s).
    # The SIGINT goes once the first periodic checkpoint exists.
    s="$scenes/thesis/predator_q1_49.toml"
    run_base "$s" --set scene.duration=6000 --out "$dir/base"
    "$mpiexec" --oversubscribe --allow-run-as-root -np 2 "$shoal" run "$s" --set scene.duration=6000 --out "$dir/ck" \
      --no-plots --quiet --checkpoint-every 20 > "$dir/ck.log" 2>&1 &
    pid=$!
    for _ in $(seq 1 6000); do
      [[ -f "$dir/ck/checkpoint.bin" ]] && break
      sleep 0.01
    done
    kill -INT $pid; wait $pid
    [[ -f "$dir/ck/checkpoint.bin" ]] || { echo "FAIL: no checkpoint after SIGINT"; cat "$dir/ck.log"; exit 1; }
    grep -q "interrupted" "$dir/ck.log" || { echo "FAIL: the run was not interrupted"; cat "$dir/ck.log"; exit 1; }
    cp -r "$dir/ck" "$dir/ck1"
    mpirun 3 "$shoal" resume "$dir/ck" --no-plots --quiet > "$dir/r3.log" 2>&1 || { echo "FAIL: resume -np 3"; cat "$dir/r3.log"; fail=1; }
    "$shoal" resume "$dir/ck1" --no-plots --quiet > "$dir/r1.log" 2>&1 || { echo "FAIL: resume without MPI"; fail=1; }
    same "$dir/base" "$dir/ck"
    same "$dir/base" "$dir/ck1"
    ;;
  scenes)
    # The other shipped thesis scenes under -np 2 and 3: no navigation (single_q*, one agent: one
    # rank owns it, the other ranks are empty), the feedback-linearising law with its plain
    # substep loop (one flag reduction per substep), forage_49 and predator_q3_49.
    for s in single_q1 single_q3 forage_49 predator_q3_49; do
      extra=()
      [[ $s == single_q3 ]] && extra=(--set control.law=feedback_linearization)
      run_base "$scenes/thesis/$s.toml" --set scene.duration=45 "${extra[@]}" --out "$dir/$s-base"
      for np in 2 3; do
        run_np $np "$dir/$s-np$np" "$dir/$s-np$np.log" "$scenes/thesis/$s.toml" --set scene.duration=45 "${extra[@]}"
        same "$dir/$s-base" "$dir/$s-np$np"
      done
    done
    ;;
  killed)
    # Rank 1 killed (SIGKILL) mid-run: mpirun ends the job naming it, never a hang; the last
    # checkpoint stays valid and resumes (without MPI) to the uninterrupted run's bits.
    s="$scenes/scale/fleet_10k.toml"
    run_base "$s" --out "$dir/base"
    "$mpiexec" --oversubscribe --allow-run-as-root -np 2 "$shoal" run "$s" --out "$dir/k" --no-plots --quiet \
      --checkpoint-every 5 > "$dir/k.log" 2>&1 &
    pid=$!
    for _ in $(seq 1 600); do [[ -f "$dir/k/checkpoint.bin" ]] && break; sleep 0.1; done
    rank1=""
    for p in $(pgrep -P $pid); do
      tr '\0' '\n' < /proc/$p/environ 2>/dev/null | grep -qx "OMPI_COMM_WORLD_RANK=1" && rank1=$p
    done
    [[ -n "$rank1" ]] || { echo "FAIL: rank 1 not found"; kill $pid; exit 1; }
    kill -9 "$rank1"
    for _ in $(seq 1 600); do kill -0 $pid 2>/dev/null || break; sleep 0.1; done
    if kill -0 $pid 2>/dev/null; then echo "FAIL: mpirun hung after rank 1 died"; kill -9 $pid; exit 1; fi
    wait $pid; code=$?
    [[ $code != 0 ]] || { echo "FAIL: exit 0 after a rank died"; fail=1; }
    grep -q "rank 1" "$dir/k.log" || { echo "FAIL: no message naming rank 1"; cat "$dir/k.log"; fail=1; }
    echo "mpirun exited $code; its message:"; grep -v "^---" "$dir/k.log"
    "$shoal" resume "$dir/k" --no-plots --quiet > "$dir/r.log" 2>&1 || { echo "FAIL: the checkpoint does not resume"; cat "$dir/r.log"; fail=1; }
    same "$dir/base" "$dir/k"
    ;;
  *) echo "unknown case $case_name"; exit 2 ;;
esac
[[ $fail == 0 ]] && rm -rf "$dir"
exit $fail
