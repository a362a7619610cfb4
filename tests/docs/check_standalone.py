#!/usr/bin/env python3
"""docs.standalone: README.md and docs/**/*.md must not point outside the repository.

Fails (exit 1, one line per finding, file:line) on:
  * a Markdown link or image whose relative target leaves the repository or does not exist;
  * a path written as ``../something`` that is not the data folder ``../shared/data``
    (configuration: tests and benchmarks read data from there, DVIO_DATA_DIR overrides);
  * references to documents that live outside the repository: the shared docs folder,
    a paper.tex/PAPER.md that is not docs/PAPER.md, issue notes, absolute /work paths.
Usage: check_standalone.py REPO_ROOT
"""
import pathlib
import re
import sys

ALLOWED_PARENT_PATHS = ("../shared/data",)
FORBIDDEN = [
    (re.compile(r"shared/docs"), "the shared docs folder is outside the repository"),
    (re.compile(r"(?<![\w/])/work/"), "an absolute path of the development machine"),
    (re.compile(r"issue(?:'s)? notes?\b|notes? (?:of|on|in) (?:the |an? )?issue", re.I),
     "issue notes are outside the repository"),
    (re.compile(r"(?<!docs/)\bpaper\.tex\b"), "paper.tex is not in the repository"),
]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
PARENT_PATH = re.compile(r"(?<![\w.])\.\./[\w.\-/]*")


def check_file(root, path):
    findings = []
    rel = path.relative_to(root)
    in_code_block = False
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        where = f"{rel}:{number}"
        if line.lstrip().startswith("```"):
            in_code_block = not in_code_block
        for pattern, why in FORBIDDEN:
            if pattern.search(line):
                findings.append(f"{where}: {why}: {line.strip()}")
        links = []
        if not in_code_block:
            for match in LINK.finditer(line):
                target = match.group(1)
                links.append(match.span())
                if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                    continue  # URL or in-page anchor
                resolved = (path.parent / target.split("#")[0]).resolve()
                if root not in resolved.parents and resolved != root:
                    findings.append(f"{where}: link leaves the repository: {target}")
                elif not resolved.exists():
                    findings.append(f"{where}: link target does not exist: {target}")
        for match in PARENT_PATH.finditer(line):
            if any(start <= match.start() < end for start, end in links):
                continue
            text = match.group(0)
            if not text.startswith(ALLOWED_PARENT_PATHS):
                findings.append(f"{where}: path outside the repository: {text}")
    return findings


def main():
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()
    files = [root / "README.md"] + sorted((root / "docs").rglob("*.md"))
    findings = []
    for f in files:
        if f.exists():
            findings += check_file(root, f)
    for line in findings:
        print(line)
    print(f"docs.standalone: {len(files)} files, {len(findings)} findings")
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
