#!/usr/bin/env bash
# Install the few Debian/Ubuntu packages the course needs beyond Python:
#   libegl1 libegl-mesa0      offscreen MuJoCo rendering (videos of runs) with MUJOCO_GL=egl
#   fonts-noto-cjk            Chinese text in plots (spinup_lite.book.use_cjk_font)
#   bubblewrap                sandbox for the autograder (spinup_lite.grade.isolation)
#   chromium chromium-driver  the headless-browser check of the built book (tests only)
#   npm                       fetches MathJax for the book (only when npm is not on the machine already)
# Does nothing when they are already there. Needs root or password-less sudo; otherwise prints the
# command to run and stops.
set -euo pipefail
packages=(libegl1 libegl-mesa0 fonts-noto-cjk chromium chromium-driver bubblewrap)
command -v npm >/dev/null || packages+=(npm)
command -v dpkg-query >/dev/null || { echo "system_deps: not a Debian/Ubuntu system; install the equivalents of: ${packages[*]}" >&2; exit 0; }
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -eq 0 ]; then
    sudo=()
elif sudo -n true 2>/dev/null; then
    sudo=(sudo -n)
else
    echo "system_deps: please run: sudo apt-get install -y ${missing[*]}   (then run make again)" >&2
    exit 1
fi
echo "system_deps: installing ${missing[*]}"
"${sudo[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
