#!/usr/bin/env bash
# ./run demo [rc1|mini|rc1-table|rc2..rc6]: the whole path on one machine (docs/cell-simulator.md,
#   "The demo"). rebarcell-server on 127.0.0.1:8080 (embedded SQLite under ./var/), demo tokens
#   and the dashboard address (printed first, so that the planning can be watched live), a
#   generated cage uploaded, planned by the real planner, approved when the plan verifies, and
#   rebarcell-cell building it; the dashboard shows it bar by bar. Ctrl-C stops everything.
#   The cage: `rc1` (default) is the reference beam on its beam jig, planned in
#   cells/beam-jig.json (docs/decisions.md "rc1 on a beam jig"; `rc1-jig` says the same);
#   `rc1-table` is rc1 lying on the table in the default cell (it does not plan completely);
#   `mini` is a 7-bar mat; rc2..rc6 the other reference cages in the default cell.
# When the plan does not verify completely, the demo says so (which bars failed and why, from the
# plan's report), does not approve it and does not start the cell; the cage and the plan are in
# the dashboard all the same.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${REBARCELL_BUILD_DIR:-build}
CAGE=${1:-rc1}
PORT=${REBARCELL_DEMO_PORT:-8080}
SCALE=${REBARCELL_DEMO_TIME_SCALE:-20}
BIN=$BUILD/bin
OUT=$BUILD/demo

say() { printf 'demo: %s\n' "$*"; }
die() { printf 'demo: %s\n' "$*" >&2; exit 1; }

# The cage to generate, its variant, and the cell the server plans in.
GENERATE=(cage generate "$CAGE")
CELL_FILE=cells/default.json
case $CAGE in
  mini | rc[2-6]) ;;
  rc1 | rc1-jig)
    CAGE=rc1-jig
    GENERATE=(cage generate rc1 --variant jig)
    CELL_FILE=cells/beam-jig.json
    ;;
  rc1-table) GENERATE=(cage generate rc1) ;;
  *) die "usage: ./run demo [rc1|mini|rc1-table|rc2..rc6] (got '$CAGE')" ;;
esac
T0=$SECONDS
elapsed() { printf '%d s' $((SECONDS - T0)); }
for b in rebarcell rebarcell-server rebarcell-cell; do [[ -x $BIN/$b ]] || die "$BIN/$b is not built (./run build)"; done
command -v jq > /dev/null || die "jq is missing (./run setup installs it)"
command -v curl > /dev/null || die "curl is missing (./run setup installs it)"

mkdir -p var "$OUT"
"$BIN/rebarcell" "${GENERATE[@]}" -o "$OUT/$CAGE.json"
"$BIN/rebarcell" cage info "$OUT/$CAGE.json"

DB=var/demo.db
rm -f "$DB" "$DB-wal" "$DB-shm" "$OUT/port"
rm -rf var/demo-cell
ENGINEER=$("$BIN/rebarcell-server" token create --db "$DB" --role engineer --label demo | tail -n 1)
VIEWER=$("$BIN/rebarcell-server" token create --db "$DB" --role viewer --label demo | tail -n 1)
CELL=$("$BIN/rebarcell-server" token create --db "$DB" --role cell --cell cell-1 --label demo | tail -n 1)

SERVER=""
CELLPID=""
WATCH=""
stop() {
  trap - EXIT INT TERM
  [[ -n $WATCH ]] && kill -TERM "$WATCH" 2> /dev/null || true
  [[ -n $CELLPID ]] && kill -TERM "$CELLPID" 2> /dev/null && wait "$CELLPID" 2> /dev/null || true
  [[ -n $SERVER ]] && kill -TERM "$SERVER" 2> /dev/null && wait "$SERVER" 2> /dev/null || true
  echo
  say "stopped (database kept in $DB; logs in $OUT/)"
}
trap stop EXIT INT TERM

"$BIN/rebarcell-server" --db "$DB" --port "$PORT" --web web --workers 1 --cell "$CELL_FILE" --port-file "$OUT/port" \
  > "$OUT/server.log" 2>&1 &
SERVER=$!
for _ in $(seq 100); do [[ -f $OUT/port ]] && break; sleep 0.1; done
[[ -f $OUT/port ]] || { cat "$OUT/server.log" >&2; die "the server did not start (log above)"; }
BASE="http://127.0.0.1:$(cat "$OUT/port")"
api() { curl -fsS -H "Authorization: Bearer $ENGINEER" "$@"; }

cat << TXT

rebarcell is running: open $BASE/ in a browser and sign in with a token
(the engineer token, to approve and replan; the planning below shows there live).
  engineer token: $ENGINEER
  viewer token:   $VIEWER
  cell token:     $CELL   (cell-1, used by rebarcell-cell)
Logs: $OUT/server.log, $OUT/cell.log. Ctrl-C stops everything.

TXT
CAGE_ID=$(api -X POST -H "Content-Type: application/json" --data-binary "@$OUT/$CAGE.json" \
  "$BASE/api/v1/cages?name=$CAGE" | jq -r .id)
say "uploaded $CAGE as cage $CAGE_ID"
JOB=$(api -X POST -H "Content-Type: application/json" --data '{"seed":1,"threads":2}' "$BASE/api/v1/cages/$CAGE_ID/plans" | jq -r .id)
say "planning $CAGE (job $JOB, the real planner and verifier; progress below)"
last=""
while :; do
  J=$(api "$BASE/api/v1/jobs/$JOB")
  state=$(jq -r .state <<< "$J")
  progress=$(jq -r '"\(.progress.done // 0)/\(.progress.total // 0) \(.progress.note // "")"' <<< "$J")
  if [[ $progress != "$last" ]]; then say "  $(elapsed) $state: $progress"; last=$progress; fi
  case $state in succeeded | failed | cancelled) break ;; esac
  sleep 1
done
[[ $state == succeeded ]] || die "the planning job $state: $(jq -r '.error // ""' <<< "$J")"
PLAN=$(jq -r .plan_id <<< "$J")
# The plan's summary from the list of the cage's plans (a plan document is tens of MB: rc1-jig's
# is 39 MB); its ETag is the document's SHA-256, which the list gives as content_hash.
ITEM=$(api "$BASE/api/v1/cages/$CAGE_ID/plans?limit=1000" | jq -c --argjson id "$PLAN" '.items[] | select(.id == $id)')
ETAG="\"$(jq -r .content_hash <<< "$ITEM")\""
verified=$(jq -r '.verified // false' <<< "$ITEM")
planned=$(jq -r '.bars_planned // 0' <<< "$ITEM")
failed=$(jq -r '.bars_failed // 0' <<< "$ITEM")

if [[ $verified == true ]]; then
  approve_from=$SECONDS
  api -X POST -H "If-Match: $ETAG" "$BASE/api/v1/plans/$PLAN/approve" > /dev/null
  say "$(elapsed): plan $PLAN verified ($planned bars) and approved in $((SECONDS - approve_from)) s (its json, rapid and bvbs programs made and stored); rebarcell-cell builds it at ${SCALE}x"
  "$BIN/rebarcell-cell" --server "$BASE" --token "$CELL" --cell cell-1 --state-dir var/demo-cell \
    --time-scale "$SCALE" > "$OUT/cell.log" 2>&1 &
  CELLPID=$!
  say "watch the cage being built in the dashboard (cage $CAGE_ID), or: tail -f $OUT/cell.log"
  # When the cell has checked the program and placed the first bar (its log says so).
  (
    checked=""
    for _ in $(seq 3000); do
      if [[ -z $checked ]] && grep -q "checked; starting it" "$OUT/cell.log" 2> /dev/null; then
        checked=1
        say "$(elapsed): the cell downloaded and checked the program and started it"
      fi
      if grep -q " bar_placed" "$OUT/cell.log" 2> /dev/null; then
        say "$(elapsed): the first bar is placed"
        break
      fi
      sleep 0.1
    done
  ) &
  WATCH=$!
else
  say "plan $PLAN does NOT verify completely: $planned bars planned and verified, $failed failed."
  say "It is not approved and the cell is not started (only a verified plan may drive the cell)."
  say "Failed bars, from the plan's report:"
  api -o "$OUT/plan.json" "$BASE/api/v1/plans/$PLAN"
  jq -r '.report.failed[]? | "  bar \(.bar) \(.mark // ""): \(.reason)"' "$OUT/plan.json" | head -n 40
  n=$(jq -r '.report.failed | length' "$OUT/plan.json")
  ((n > 40)) && say "  ... and $((n - 40)) more (GET $BASE/api/v1/plans/$PLAN)"
  say "The cage and this plan (with every failure) are in the dashboard (cage $CAGE_ID, plan $PLAN)."
fi
wait "$SERVER"
