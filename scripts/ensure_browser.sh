#!/usr/bin/env bash
# The report and datasheet tests render HTML in headless Chromium and the datasheet's PDF
# pages with pdftoppm. Install Debian's chromium and poppler-utils (pdftoppm) when they
# are missing and we may (root with apt-get); otherwise say in one line what to install.
set -euo pipefail
missing=()
if ! command -v chromium >/dev/null 2>&1 && ! command -v chromium-browser >/dev/null 2>&1; then
  missing+=(chromium)
fi
if ! command -v pdftoppm >/dev/null 2>&1; then
  missing+=(poppler-utils)
fi
if [ "${#missing[@]}" -eq 0 ]; then
  exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "make: installing Debian's ${missing[*]} (headless browser and PDF rasterizer for the report and datasheet tests)"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${missing[@]}" >/dev/null
  exit 0
fi
echo "make test needs ${missing[*]} (headless Chromium for the report test, pdftoppm for the datasheet test): install them (Debian/Ubuntu: sudo apt-get install ${missing[*]}) and run make test again" >&2
exit 1
