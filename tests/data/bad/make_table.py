"""Prints the corpus tables of docs/manifest.md ("The bad-input corpus") from the .expected
files: `python tests/data/bad/make_table.py` and paste over the tables there."""
import sys
from pathlib import Path
BAD = Path(__file__).resolve().parent
KINDS = [("manifest", "Manifests (`validate` and `run`)"), ("mesh", "Mesh obstacles (a manifest beside each mesh)"),
         ("bvh", "BVH clip files (`clip-info FILE`)"), ("gltf", "glTF / GLB clip files (`clip-info FILE`)"),
         ("args", "Command-line arguments (the `.args` file's command line)")]
out = []
for kind, title in KINDS:
    out.append(f"\n**{title}**\n\n| case | exit | error |\n|---|---|---|")
    for exp in sorted((BAD / kind).glob("*.expected")):
        case = exp.name[:-len(".expected")]
        code, err = exp.read_text().splitlines()
        err = err[len("error: "):]
        prefix = f"{{bad}}/{kind}/{case}: "
        if err.startswith(prefix):
            err = err[len(prefix):]
        err = err.replace("{bad}/", "")
        if kind == "args":
            case = f"{case}: `{(BAD / kind / case).read_text().strip()}`"
        else:
            case = f"`{case}`"
        err = err.replace("|", "\\|")
        out.append(f"| {case} | {code.split()[1]} | `{err}` |")
print("\n".join(out))
