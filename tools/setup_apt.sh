#!/usr/bin/env bash
# Installs the Debian packages in tools/apt-packages.txt that are missing.
# Quick when everything is there: dpkg is asked first, apt only when needed.
# A package marked `optional` that apt cannot install is reported, not fatal.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
wanted=() optional=()
while read -r name flag; do
    case "$name" in ''|'#'*) continue ;; esac
    if [ "${flag:-}" = optional ]; then optional+=("$name"); else wanted+=("$name"); fi
done <"$here/apt-packages.txt"
installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
missing=() missing_optional=()
for p in "${wanted[@]}"; do installed "$p" || missing+=("$p"); done
for p in "${optional[@]}"; do installed "$p" || missing_optional+=("$p"); done
if [ ${#missing[@]} -eq 0 ] && [ ${#missing_optional[@]} -eq 0 ]; then
    echo "apt: all $(( ${#wanted[@]} + ${#optional[@]} )) packages present"
    exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
$SUDO apt-get update -qq
if [ ${#missing[@]} -gt 0 ]; then
    echo "apt: installing ${missing[*]}"
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
for p in "${missing_optional[@]}"; do
    echo "apt: installing optional $p"
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "$p" \
        || echo "apt: optional package $p not installable here; the gates that need it are skipped"
done
