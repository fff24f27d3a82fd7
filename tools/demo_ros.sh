#!/usr/bin/env bash
# The ROS part of `make demo`: bring up planner_node and winch_sim_node (config/demo_nodes.yaml)
# and the recorder, request experiment 1 over the service, execute it through the action with
# per-step progress, stop, write the review report from the bag; then a goal given as a pose
# across the frame (the planner chooses the final configuration), recorded and reported the same
# way; and say where the bags and reports are.
# DDS stays on this machine (localhost discovery) in a domain of its own unless ROS_DOMAIN_ID is set.
set -euo pipefail
cd "$(dirname "$0")/.."
CLI=${CLI:-.venv/bin/cdpr-reconfig}
OUT=${OUT:-out}
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 101 ))}
export FASTDDS_BUILTIN_TRANSPORTS=${FASTDDS_BUILTIN_TRANSPORTS:-UDPv4}
mkdir -p "$OUT"
BAG=$OUT/experiment_1_bag
REPORT=$OUT/experiment_1_report
GOAL_BAG=$OUT/goal_pose_bag
GOAL_REPORT=$OUT/goal_pose_report
GOAL=1.0,3.0,2.4
rm -rf "$BAG" "$GOAL_BAG"
LOG=$(mktemp -t cdpr-bringup.XXXXXX)
RECLOG=$(mktemp -t cdpr-record.XXXXXX)
BRINGUP= RECORDER=
# SIGTERM: a background job of a script ignores SIGINT; bringup and record stop cleanly on either.
stop() {
  for pid in $RECORDER $BRINGUP; do kill -TERM "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; done
  rm -f "$LOG" "$RECLOG"
}
trap stop EXIT
wait_for() {  # wait_for LOGFILE PATTERN PID WHAT
  for _ in $(seq 300); do
    grep -q "$2" "$1" && return 0
    if ! kill -0 "$3" 2>/dev/null; then cat "$1" >&2; echo "demo: $4 failed" >&2; exit 1; fi
    sleep 0.1
  done
  cat "$1" >&2; echo "demo: $4 not ready in 30 s" >&2; exit 1
}
"$CLI" bringup --params config/demo_nodes.yaml > "$LOG" 2>&1 &
BRINGUP=$!
wait_for "$LOG" "bringup: .* ready" "$BRINGUP" "bringup"
"$CLI" record --output "$BAG" > "$RECLOG" 2>&1 &
RECORDER=$!
wait_for "$RECLOG" "record: recording" "$RECORDER" "the recorder"
echo "== planner_node and winch_sim_node up, recording every /cdpr/* topic to $BAG (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
"$CLI" status
echo; echo "== request experiment 1 over /cdpr/plan_reconfiguration: C_fin at r_fin, 12 cables"
"$CLI" request --goal 8:1,4:2,5:3,7:4,16:5,12:6,13:7,15:8 --goal-position 4.05,2,1.83 --max-cables 12
echo; echo "== execute it over /cdpr/execute_reconfiguration"
"$CLI" execute
sleep 1  # the last statuses reach the recorder
kill -TERM "$RECORDER"; wait "$RECORDER" || true; RECORDER=
tail -n +2 "$RECLOG" | grep -v "^record: recording" || true
echo; echo "== review report from the bag alone"
"$CLI" report "$BAG" --output "$REPORT" --force
echo; echo "== goal given as a pose across the frame: ($GOAL) m, the planner chooses the final configuration"
"$CLI" record --output "$GOAL_BAG" > "$RECLOG" 2>&1 &
RECORDER=$!
wait_for "$RECLOG" "record: recording" "$RECORDER" "the recorder"
"$CLI" request --goal-position "$GOAL" --max-cables 12
echo; echo "== execute it over /cdpr/execute_reconfiguration"
"$CLI" execute
sleep 1
kill -TERM "$RECORDER"; wait "$RECORDER" || true; RECORDER=
tail -n +2 "$RECLOG" | grep -v "^record: recording" || true
echo; echo "== review report of the goal-by-pose run"
"$CLI" report "$GOAL_BAG" --output "$GOAL_REPORT" --force
echo; echo "bags:    $BAG, $GOAL_BAG (rosbag2 MCAP; cdpr-reconfig replay DIR, or ros2 bag play DIR)"
echo "reports: $REPORT/index.html, $GOAL_REPORT/index.html"
