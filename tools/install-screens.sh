#!/bin/sh
# Install what the tests that look at pictures as a person would need: a headless browser
# (Debian's chromium: the run plot's index.html, the campaign's report.html) and a virtual
# screen (xvfb; x11-apps' xwd and x11-utils' xwininfo: the MuJoCo viewer's window, its
# screenshot, and that it closed).
#
# Idempotent: installs nothing when every command is found. Otherwise it installs the
# Debian packages with apt-get (as root, or through sudo when available). Without them
# those tests skip, naming what is missing; nothing else needs them.
#   chromium: chromium    Xvfb: xvfb    xwd: x11-apps    xwininfo: x11-utils
# Usage: tools/install-screens.sh
set -eu

missing=""
command -v chromium >/dev/null 2>&1 || missing="$missing chromium"
command -v Xvfb >/dev/null 2>&1 || missing="$missing xvfb"
command -v xwd >/dev/null 2>&1 || missing="$missing x11-apps"
command -v xwininfo >/dev/null 2>&1 || missing="$missing x11-utils"
if [ -z "$missing" ]; then
    echo "install-screens: chromium, Xvfb, xwd and xwininfo found"
    exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "install-screens: missing$missing and no apt-get; the browser and viewer tests" \
         "will skip" >&2
    exit 1
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then SUDO=sudo; else
        echo "install-screens: need root (or sudo) to apt-get install$missing" >&2
        exit 1
    fi
fi
echo "install-screens: installing$missing"
$SUDO apt-get update -qq
# shellcheck disable=SC2086  # the package list is meant to split
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
