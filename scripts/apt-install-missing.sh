#!/usr/bin/env bash
# Installs those of the given Debian packages that are not installed yet (apt, with sudo when not
# root); a no-op in a second when all are. Used by setup-deps.sh and fuzz.sh.
#   bash scripts/apt-install-missing.sh LABEL PACKAGE...   # LABEL prefixes the message
set -euo pipefail
label="$1"
shift
missing=()
for p in "$@"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "$label: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
