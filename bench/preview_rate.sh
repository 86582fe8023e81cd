#!/usr/bin/env bash
# The preview's ray rate against the headless render's, same scene and size, under Xvfb,
# interleaved: bench/preview_rate.sh [PRISM] [SCENE] [ROUNDS]. The scene's spp is raised so
# the preview never runs out of samples (it idles once the scene's spp is reached).
set -euo pipefail
prism=${1:-target/release/prism}
scene=${2:-scenes/showcase.toml}
rounds=${3:-3}
work=$(mktemp -d)
# The copy sits beside the original so relative asset paths still resolve.
copy="$(dirname "$scene")/.preview_rate_$$.toml"
trap 'rm -rf "$work" "$copy"' EXIT
python3 - "$scene" "$copy" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
if re.search(r"(?m)^spp\s*=", text):
    text = re.sub(r"(?m)^spp\s*=.*$", "spp = 4096", text, count=1)
elif "[render]" in text:
    text = text.replace("[render]", "[render]\nspp = 4096", 1)
else:
    text += "\n[render]\nspp = 4096\n"
open(sys.argv[2], "w").write(text)
PY
for round in $(seq "$rounds"); do
  preview=$(xvfb-run -a -s "-screen 0 800x600x24" "$prism" preview "$copy" --width 640 --height 360 \
    --frames 90 --screenshot "$work/shot.png" 2>&1 | grep -o '[0-9.]* Mrays/s;' | grep -o '^[0-9.]*')
  headless=$("$prism" render "$copy" --width 640 --height 360 --spp 24 -o "$work/h.png" 2>&1 \
    | grep -o '[0-9.]* Mrays/s' | grep -o '^[0-9.]*')
  echo "round $round: preview $preview Mrays/s, headless $headless Mrays/s, ratio $(python3 -c "print(f'{$preview / $headless:.2f}')")"
done
