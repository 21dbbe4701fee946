#!/usr/bin/env bash
# Builds assets/fonts/cjk-subset.ttf: WenQuanYi Micro Hei (Debian's
# fonts-wqy-microhei, Apache-2.0; LICENSE-wqy-microhei.txt here) cut down
# with fonttools' pyftsubset to the characters the studio shows in CJK: the
# shipped layouts (assets/layouts/characters.txt) and the stroke names.
# egui's default fonts have no CJK glyphs. Run it after changing the
# character list or ui-characters.txt (the stroke names, the Chinese command
# verbs, punctuation); its output is committed (a few kB).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
font=/usr/share/fonts/truetype/wqy/wqy-microhei.ttc
if [ ! -f "$font" ]; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends fonts-wqy-microhei >/dev/null
fi
venv="${LFD_CACHE:-$HOME/.cache/lfd-studio}/fonttools-venv"
if [ ! -x "$venv/bin/pyftsubset" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet "fonttools==4.60.1"
fi
text="$(grep -v '^#' "$here/../layouts/characters.txt" | tr -d ' \n')$(cat "$here/ui-characters.txt")"
"$venv/bin/pyftsubset" "$font" --font-number=0 --text="$text" \
  --output-file="$here/cjk-subset.ttf" --no-hinting --desubroutinize
cp /usr/share/doc/fonts-wqy-microhei/copyright "$here/LICENSE-wqy-microhei.txt"
echo "wrote $here/cjk-subset.ttf ($(wc -c < "$here/cjk-subset.ttf") bytes, ${#text} characters)"
