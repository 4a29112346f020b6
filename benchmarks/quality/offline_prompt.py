"""Which motion does the offline prompt pick? (issue 21) The prompt → motion table.

For every prompt of the AniClipart benchmark (``../shared/cliparts/prompts.json``)
and of the repo's cliparts, :func:`flexiclip.mocap.prompt_match.match_prompt`'s
choice and the words that made it. No run, no model: prints JSON and, with
``--markdown``, a table.

    python -m benchmarks.quality.offline_prompt --markdown
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from benchmarks._lib.paths import SHARED_CLIPARTS
from flexiclip.mocap.prompt_match import match_prompt


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--prompts", type=Path, default=SHARED_CLIPARTS / "prompts.json",
                   help="JSON object name → prompt (default: the AniClipart samples' prompts.json)")
    p.add_argument("--markdown", action="store_true")
    args = p.parse_args(argv)
    prompts = json.loads(args.prompts.read_text(encoding="utf-8")) if args.prompts.is_file() else {}
    rows = []
    for name, prompt in prompts.items():
        motion, words = match_prompt(prompt)
        rows.append({"clipart": name, "prompt": prompt, "motion": motion, "matched": words})
    if args.markdown:
        print("| clipart | prompt | motion | matched words |\n|---|---|---|---|")
        for r in rows:
            print(f"| {r['clipart']} | {r['prompt']} | {r['motion']} | {', '.join(r['matched']) or '(none)'} |")
    else:
        print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
