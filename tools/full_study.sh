#!/bin/bash
# The full-size study, carried from sitting to sitting and machine to machine by run digests
# (docs/reproduction.md, "Carrying the study across machines").
#
#   tools/full_study.sh run [LEDGER]      restore results/full-size/*.csv.gz into LEDGER (default
#                                         study.sqlite), then run what is missing of each experiment
#                                         below, in order (2 workers, nice 19; Ctrl-C stops cleanly)
#   tools/full_study.sh digest [LEDGER]   write the runs of LEDGER that no digest holds yet as one new
#                                         file per experiment and profile (…-N.csv.gz), to commit
#
# A sitting: `tools/full_study.sh run /work/study/study.sqlite` in the background, and before the
# sitting ends: stop it (`pkill -f tools/full_study.sh; pkill -TERM -f "swarmforage experiment"`:
# a background job ignores Ctrl-C's SIGINT, and SIGTERM stops a sweep as cleanly, its finished
# runs stored), `tools/full_study.sh digest /work/study/study.sqlite`, commit the new files.
set -euo pipefail
cd "$(dirname "$0")/.."
ACTION=${1:?"usage: tools/full_study.sh run|digest [LEDGER]"}
LEDGER=${2:-study.sqlite}
SF=.venv/bin/swarmforage
DIGESTS=results/full-size
# What the full-size report still needs, in the order it is run (the others are complete in it).
JOBS=("vision-foraging paper" "gains paper" "gains original" "vision-foraging original")

shards() {  # the digests of one experiment and profile, oldest first
    ls "$DIGESTS/$1-$2-"*.csv.gz 2>/dev/null | sort -V || true
}

case "$ACTION" in
run)
    [ -x "$SF" ] || make install
    all=$(ls "$DIGESTS"/*.csv.gz 2>/dev/null || true)
    if [ -n "$all" ]; then
        # shellcheck disable=SC2086
        $SF ledger restore $all --into "$LEDGER"
    fi
    for job in "${JOBS[@]}"; do
        set -- $job
        echo "== $(date -u +%FT%TZ) $1 $2"
        nice -n 19 $SF experiment "$1" --profile "$2" --store "$LEDGER" --workers 2
    done
    echo "== $(date -u +%FT%TZ) all done"
    ;;
digest)
    mkdir -p "$DIGESTS"
    for job in "${JOBS[@]}"; do
        set -- $job
        mapfile -t earlier < <(shards "$1" "$2")
        out="$DIGESTS/$1-$2-$(( ${#earlier[@]} + 1 )).csv.gz"
        after=()
        [ ${#earlier[@]} -gt 0 ] && after=(--after "${earlier[@]}")
        if ! msg=$($SF ledger digest "$LEDGER" --experiment "$1" --profile "$2" --out "$out" "${after[@]}" 2>&1); then
            case "$msg" in
            *"holds no runs"*) echo "$1 $2: no new runs" ;;
            *) echo "$msg" >&2; exit 2 ;;
            esac
        else
            echo "$1 $2: $msg"
        fi
    done
    ;;
*)
    echo "usage: tools/full_study.sh run|digest [LEDGER]" >&2
    exit 2
    ;;
esac
