#!/usr/bin/env bash
# Rebuilds stewart/assets/vendor/three.min.js (and its licence) from the npm registry: the parts of
# three.js listed in stewart/assets/three-entry.js, bundled and minified by esbuild into one classic
# script defining the global `THREE`. Only needed to change the three.js version or the list of
# parts; the bundle is committed, so building and testing need neither Node.js nor npm.
# Usage: scripts/vendor-three.sh   (needs node and npm; writes nothing outside stewart/assets/vendor)
set -euo pipefail

THREE_VERSION=0.187.0
ESBUILD_VERSION=0.28.2

root="$(cd "$(dirname "$0")/.." && pwd)"
assets="$root/stewart/assets"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

cd "$work"
npm init -y >/dev/null
npm install --no-audit --no-fund --save-exact "three@$THREE_VERSION" "esbuild@$ESBUILD_VERSION" >/dev/null
cp "$assets/three-entry.js" entry.js
npx esbuild entry.js --bundle --minify --format=iife --global-name=THREE \
    --target=es2020 --legal-comments=none \
    --banner:js="/* three.js ${THREE_VERSION} (MIT licence, see three.LICENSE), parts listed in three-entry.js; built by scripts/vendor-three.sh */" \
    --outfile=three.min.js

# The bundle is inlined into a <script> element: it must not contain a closing tag.
if grep -qi '</script' three.min.js; then
    echo "three.min.js contains '</script': it cannot be inlined" >&2
    exit 1
fi
cp three.min.js "$assets/vendor/three.min.js"
cp node_modules/three/LICENSE "$assets/vendor/three.LICENSE"
ls -l "$assets/vendor"
