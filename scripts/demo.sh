#!/usr/bin/env bash
# ./run demo [rcN]: the rc6 summary, then the service with its dashboard on 127.0.0.1:8080
# (embedded SQLite under ./var/), the reference cages rc1 and rcN uploaded, until Ctrl-C.
# Planning, approval and the cell simulator join the demo as their issues land ([P2], [CELL]).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${REBARCELL_BUILD_DIR:-build}
CAGE=${1:-rc6}
PORT=${REBARCELL_DEMO_PORT:-8080}
BIN=$BUILD/bin

mkdir -p var "$BUILD/demo"
"$BIN/rebarcell" cage generate "$CAGE" -o "$BUILD/demo/$CAGE.json"
"$BIN/rebarcell" cage info "$BUILD/demo/$CAGE.json"

if [[ ! -x $BIN/rebarcell-server ]]; then
  echo "demo: no rebarcell-server in $BIN; the summary above is the whole demo" >&2
  exit 0
fi
DB=var/demo.db
rm -f "$DB" "$DB-wal" "$DB-shm"
ENGINEER=$("$BIN/rebarcell-server" token create --db "$DB" --role engineer | tail -n 1)
VIEWER=$("$BIN/rebarcell-server" token create --db "$DB" --role viewer | tail -n 1)
"$BIN/rebarcell-server" --db "$DB" --port "$PORT" --web web --workers 1 --port-file "$BUILD/demo/port" \
  > "$BUILD/demo/server.log" 2>&1 &
SERVER=$!
trap 'kill -TERM $SERVER 2>/dev/null; wait $SERVER 2>/dev/null; echo; echo "demo: stopped"' EXIT INT TERM
for _ in $(seq 100); do [[ -f $BUILD/demo/port ]] && break; sleep 0.1; done
[[ -f $BUILD/demo/port ]] || { cat "$BUILD/demo/server.log" >&2; exit 1; }
BASE="http://127.0.0.1:$(cat "$BUILD/demo/port")"
for c in rc1 "$CAGE"; do
  [[ -f $BUILD/demo/$c.json ]] || "$BIN/rebarcell" cage generate "$c" -o "$BUILD/demo/$c.json"
  curl -fsS -X POST -H "Authorization: Bearer $ENGINEER" -H "Content-Type: application/json" \
    --data-binary "@$BUILD/demo/$c.json" "$BASE/api/v1/cages?name=$c" > /dev/null
  echo "demo: uploaded $c"
done
cat <<TXT

rebarcell is running: open $BASE/ in a browser.
  engineer token: $ENGINEER
  viewer token:   $VIEWER
(paste one at "Sign in"). Server log: $BUILD/demo/server.log. Ctrl-C stops everything.
TXT
wait $SERVER
