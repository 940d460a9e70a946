#!/usr/bin/python3
"""The include graph follows the layers of docs/layout.md: no folder includes a folder above it,
kernels/ includes only lib/core's pure headers, and lib/core includes nothing of the others.

    tests/layers/check_layers.py SOURCE_DIR        (CTest runs it; exit 1 names each violation)
"""
import pathlib
import re
import sys

# Each folder and the folders it builds on directly; the allowed set is their closure.
BUILDS_ON = {
    "core": [],
    "kernels": ["core"],
    "mesh": ["kernels"],
    "amr": ["mesh"],
    "kdtree": ["amr"],
    "store": ["kdtree"],
    "preprocess": ["store"],
    "import": ["preprocess"],
    "image": ["kernels"],
    "inspect": ["store", "image"],
    "stream": ["store"],
    "render": ["stream", "image"],
    "synth": ["import"],
}
KERNEL_CORE = {"core/hostdev.h", "core/math.h", "core/span.h"}


def closure(folder, seen=None):
    seen = set() if seen is None else seen
    for below in BUILDS_ON[folder]:
        if below not in seen:
            seen.add(below)
            closure(below, seen)
    return seen


def main():
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")
    include = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
    problems = []
    sources = [p for p in root.glob("kernels/*") if p.suffix in {".h", ".cuh"}]
    sources += [p for p in root.glob("lib/**/*") if p.suffix in {".h", ".cuh", ".cpp", ".cu"}]
    for path in sorted(sources):
        rel = path.relative_to(root)
        folder = rel.parts[0] if rel.parts[0] == "kernels" else rel.parts[1]
        if folder not in BUILDS_ON:
            problems.append(f"{rel}: folder '{folder}' is not in the layer table (docs/layout.md)")
            continue
        allowed = closure(folder) | {folder}
        for name in include.findall(path.read_text()):
            top = name.split("/")[0]
            if "/" not in name or top not in BUILDS_ON:
                continue  # a local or generated header
            if folder == "kernels" and top == "core" and name not in KERNEL_CORE:
                problems.append(f"{rel}: kernels/ includes {name}, not one of core's pure headers")
            elif top not in allowed:
                problems.append(f"{rel}: {folder} includes {name}, from '{top}' above it")
    for p in problems:
        print(p)
    print(f"check_layers: {len(sources)} files, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
