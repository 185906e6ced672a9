#!/usr/bin/env bash
# Reproduce the contact model shipped in src/carote/contact/models/default.npz (issue 12 section 5).
#
#   scripts/train_default_model.sh [DATA...]
#
# DATA: dataset folders or collections (default: $CAROTE_CONTACT_DATA). The shipped model was
# trained on the default collection, built with
#   carote contact dataset --preset default --out DATA --workers 2
# (8 whole-course episodes of each shipped course: flat, mixed, rubble, stairs, step; seed 0).
# The same data and seed give a byte-identical file; training takes about 10 s on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$#" -eq 0 ]; then
    if [ -z "${CAROTE_CONTACT_DATA:-}" ]; then
        echo "usage: $0 DATA... (or set CAROTE_CONTACT_DATA); build DATA with" \
            "carote contact dataset --preset default --out DATA" >&2
        exit 2
    fi
    set -- "$CAROTE_CONTACT_DATA"
fi
PYTHON="${PYTHON:-python}"
PYTHONPATH=src "$PYTHON" -m carote.cli contact train --data "$@" \
    --out src/carote/contact/models/default.npz --seed 0
