#!/usr/bin/env bash
# The ROS part of `make demo`: bring up planner_node and winch_sim_node (config/demo_nodes.yaml),
# request experiment 1 over the service, execute it through the action with per-step progress,
# print the final attached set and the largest pose and tension errors, stop both nodes.
# DDS stays on this machine (localhost discovery) in a domain of its own unless ROS_DOMAIN_ID is set.
set -euo pipefail
cd "$(dirname "$0")/.."
CLI=${CLI:-.venv/bin/cdpr-reconfig}
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 101 ))}
export FASTDDS_BUILTIN_TRANSPORTS=${FASTDDS_BUILTIN_TRANSPORTS:-UDPv4}
LOG=$(mktemp -t cdpr-bringup.XXXXXX)
"$CLI" bringup --params config/demo_nodes.yaml > "$LOG" 2>&1 &
BRINGUP=$!
# SIGTERM: a background job of a script ignores SIGINT; bringup stops both nodes on either.
stop() { kill -TERM "$BRINGUP" 2>/dev/null || true; wait "$BRINGUP" 2>/dev/null || true; rm -f "$LOG"; }
trap stop EXIT
for _ in $(seq 300); do
  grep -q "bringup: .* ready" "$LOG" && break
  if ! kill -0 "$BRINGUP" 2>/dev/null; then cat "$LOG" >&2; echo "demo: bringup failed" >&2; exit 1; fi
  sleep 0.1
done
grep -q "bringup: .* ready" "$LOG" || { cat "$LOG" >&2; echo "demo: nodes not ready in 30 s" >&2; exit 1; }
echo "== planner_node and winch_sim_node up (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
"$CLI" status
echo; echo "== request experiment 1 over /cdpr/plan_reconfiguration: C_fin at r_fin, 12 cables"
"$CLI" request --goal 8:1,4:2,5:3,7:4,16:5,12:6,13:7,15:8 --goal-position 4.05,2,1.83 --max-cables 12
echo; echo "== execute it over /cdpr/execute_reconfiguration"
"$CLI" execute
