#!/usr/bin/env bash
# Regenerate the README images from the built-in scenarios:  bash docs/images/make_images.sh
# Each image is the figure.png that `gyroavoid run` draws for the scenario, copied here.
# Set GYROAVOID to use another command (default: gyroavoid on PATH).
set -euo pipefail
cd "$(dirname "$0")/../.."
G=${GYROAVOID:-gyroavoid}

for s in paper-satellite paper-quadrotor paper-fleet mesh-u-trap mesh-arch; do
    if ! $G list | grep -q "^$s "; then
        echo "make_images: $s is not a built-in scenario (yet); skipped" >&2
        continue
    fi
    $G run "$s" --out "runs/$s"
    cp "runs/$s/figure.png" "docs/images/$s.png"
done
