#!/usr/bin/env bash
# The report test renders index.html in headless Chromium. Install Debian's chromium when
# it is missing and we may (root with apt-get); otherwise say in one line what to install.
set -euo pipefail
if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
  exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  echo "make: installing Debian's chromium (headless browser for the report test)"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq chromium >/dev/null
  exit 0
fi
echo "make test needs a headless Chromium for the report test: install it (Debian/Ubuntu: sudo apt-get install chromium) and run make test again" >&2
exit 1
