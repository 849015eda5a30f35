"""The README names only what exists: every repository path it puts in
backticks, every Markdown link into the checkout, every ``coop``
subcommand, every option written after one (and, in a synopsis line, every
option the subcommand has), every named scenario and Kawasaki variant, every
``python -m`` module and every ``make`` target; and every scenario text it
shows (a backticked YAML map, alone or after ``--scenario-text``) is one the
scenario loader accepts.

Outputs are told apart from sources: paths under ``out/`` are what runs
write, and a bare file name (``summary.json``) that is no file of the
checkout must be one the code writes (it appears in a string of the
package's or benchmarks' sources).
"""

import argparse
import fnmatch
import re
import subprocess
from pathlib import Path

import pytest

from coopmanip.diagrams.cli.arguments import add_scenario_options
from coopmanip.diagrams.cli.main import make_parser
from coopmanip.diagrams.config.errors import ScenarioError
from coopmanip.diagrams.config.scenario import named_scenarios
from coopmanip.diagrams.controllers.kawasaki.config import KAWASAKI_VARIANTS
from coopmanip.diagrams.run.scenarios import load_scenario

ROOT = Path(__file__).resolve().parents[1]
# What a file name ends with for a backticked word to be taken as a path
# when it has no "/" (``lyapunov.V`` and ``np.linalg.solve`` are not).
PATH_EXTENSIONS = {"py", "md", "yaml", "yml", "json", "jsonl", "npz", "png", "html", "csv", "xml", "sdf",
                   "toml", "txt", "ipynb", "cfg", "ini", "sh"}
PATH_LIKE = re.compile(r"^[\w.*\-/]+$")
# Where the code that writes outputs lives.
SOURCE_FOLDERS = ("diagrams", "systems", "benchmarks")
SKIPPED_FOLDERS = {".git", ".venv", "out", "build", "dist", "__pycache__", ".pytest_cache", ".ruff_cache"}


def checkout_files(root):
    """Relative paths of the checkout's files: tracked and new, not ignored
    (what a fresh clone or the wheel's build sees), from git when it can
    tell, else by walking the folder."""
    try:
        listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                                cwd=root, capture_output=True, check=True).stdout.decode()
        files = [f for f in listed.split("\0") if f and (root / f).is_file()]
    except (OSError, subprocess.CalledProcessError):
        files = [str(p.relative_to(root)) for p in root.rglob("*")
                 if p.is_file() and not SKIPPED_FOLDERS & set(p.relative_to(root).parts)
                 and not any(part.endswith(".egg-info") for part in p.parts)]
    return sorted(files)


class Checkout:
    """The files, folders and source text a README is checked against."""

    def __init__(self, root):
        self.root = root
        self.files = checkout_files(root)
        folders = set()
        for f in self.files:
            parts = Path(f).parts
            folders.update(str(Path(*parts[:i])) for i in range(1, len(parts)))
        self.folders = folders
        self.names = {Path(f).name for f in self.files} | {Path(d).name for d in folders}
        self.sources = "\n".join(
            (root / f).read_text(errors="replace") for f in self.files
            if f.endswith(".py") and Path(f).parts[0] in SOURCE_FOLDERS)
        makefile = root / "Makefile"
        targets = re.findall(r"^([\w.-]+)\s*:", makefile.read_text(), re.MULTILINE) if makefile.exists() else []
        self.make_targets = set(targets)

    def has_path(self, path):
        path = path.rstrip("/")
        if "*" in path:
            return any(fnmatch.fnmatch(f, path) for f in [*self.files, *self.folders])
        return path in self.folders or path in self.files

    def has_name(self, name):
        name = name.rstrip("/")
        return any(fnmatch.fnmatch(n, name) for n in self.names)

    def writes(self, name):
        """Whether ``name`` appears in a string of the sources (an output
        file or folder the code writes)."""
        return re.search(r"[\"'/]" + re.escape(name) + r"[\"'/]", self.sources) is not None


def split_readme(text):
    """(lines of the fenced code blocks, backticked spans outside them); an
    indented code line that opens with "[" or "-" continues the command
    above it (a synopsis on two lines)."""
    code, prose, fenced = [], [], False
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif fenced and code and line[:1].isspace() and line.lstrip().startswith(("[", "-")):
            code[-1] += " " + line.strip()
        elif fenced:
            code.append(line)
        else:
            prose.append(line)
    return code, re.findall(r"`([^`\n]+)`", "\n".join(prose))


def subcommands(parser):
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return action.choices


def options(parser):
    """{option string: the action it belongs to} of ``parser``, without help."""
    return {s: a for a in parser._actions for s in a.option_strings if not isinstance(a, argparse._HelpAction)}


def scenario_option_strings():
    parser = argparse.ArgumentParser()
    add_scenario_options(parser, duration=True)
    return set(options(parser))


def values_after(tokens, i):
    """The words after ``tokens[i]`` up to the next option or bracket, with
    "|" between alternatives dropped; UPPER-CASE placeholders left out."""
    values = []
    for token in tokens[i + 1:]:
        if token.startswith(("-", "[", "#")) or token == "]":
            break
        word = token.rstrip("]")
        if word and word != "|" and not word.isupper():
            values.append(word)
        if token.endswith("]"):
            break
    return values


def check_path(token, checkout):
    """A problem with the path-like word ``token``, or None."""
    token = token.rstrip(".,;:)")
    if not PATH_LIKE.match(token) or token.startswith("-"):
        return None
    last = token.rstrip("/").rsplit("/", 1)[-1]
    if "/" not in token and last.rsplit(".", 1)[-1] not in PATH_EXTENSIONS:
        return None
    if token.startswith("out/"):
        return None  # what the runs write
    if checkout.has_path(token):
        return None
    top = token.split("/", 1)[0]
    if "/" in token.rstrip("/") and top in checkout.folders:
        return f"`{token}`: no such path in the checkout"
    if "/" not in token.rstrip("/") and checkout.has_name(token):
        return None
    # An output: its file or folder name must be one the code writes.
    written = [p for p in token.rstrip("/").split("/") if "*" not in p]
    if written and checkout.writes(written[-1]):
        return None
    return f"`{token}`: neither a file of the checkout nor one the code writes"


def check_command(words, parser, checkout, *, synopsis=False):
    """Problems with one command line (split into words): ``coop SUB ...``,
    ``python -m MODULE``, ``make TARGET``, or bare ``--options``."""
    problems = []
    commands = subcommands(parser)
    if "#" in words:
        words = words[:words.index("#")]
    starts = [i for i, w in enumerate(words) if w == "coop" and i + 1 < len(words)]
    for n, i in enumerate(starts):
        name = words[i + 1]
        if name.startswith(("[", "-")) or name.isupper():
            continue
        if name not in commands:
            problems.append(f"`coop {name}`: no such subcommand (have: {', '.join(commands)})")
            continue
        sub = commands[name]
        accepted = options(sub)
        rest = words[i + 2: starts[n + 1] if n + 1 < len(starts) else len(words)]
        named = set()
        for j, word in enumerate(rest):
            for option in re.findall(r"--[A-Za-z][\w-]*", word):
                if option not in accepted:
                    problems.append(f"`coop {name} {option}`: not an option of coop {name}")
                    continue
                named.add(accepted[option])
                if option == "--scenario":
                    for scenario in values_after(rest, j):
                        if scenario not in named_scenarios():
                            problems.append(f"`--scenario {scenario}`: no such scenario")
                if option == "--variants":
                    for variant in values_after(rest, j):
                        if variant not in KAWASAKI_VARIANTS:
                            problems.append(f"`--variants {variant}`: no such Kawasaki variant")
        if synopsis:
            line = " ".join(rest)
            if "scenario options" in line:
                named |= {accepted[s] for s in scenario_option_strings() if s in accepted}
            missing = [a.option_strings[0] for a in sub._actions
                       if a.option_strings and not isinstance(a, argparse._HelpAction) and a not in named]
            if missing:
                problems.append(f"`coop {name} {line}`: the synopsis leaves out {', '.join(missing)}")
    if not starts and words and words[0].startswith("--"):
        everything = {s for sub in commands.values() for s in options(sub)}
        for option in re.findall(r"--[A-Za-z][\w-]*", words[0]):
            if option not in everything:
                problems.append(f"`{option}`: no coop subcommand takes it")
    for i, word in enumerate(words[:-2]):
        if word.endswith("python") and words[i + 1] == "-m":
            module = words[i + 2]
            relative = module.removeprefix("coopmanip.").replace(".", "/")
            if not (checkout.has_path(f"{relative}.py") or checkout.has_path(f"{relative}/__main__.py")):
                problems.append(f"`python -m {module}`: no such module in the checkout")
    if words[:1] == ["make"] and len(words) > 1 and words[1] not in checkout.make_targets:
        problems.append(f"`make {words[1]}`: no such target in the Makefile")
    return problems


def check_scenario_text(span):
    """A problem with the scenario text in ``span`` (a YAML map, or an
    option line holding ``--scenario-text "..."``), or None."""
    quoted = re.search(r"--scenario-text\s+([\"'])(.*?)\1", span)
    text = quoted.group(2) if quoted else span
    if not (text.startswith("{") and text.endswith("}") and ":" in text) or "<" in text:
        return None
    try:
        load_scenario(text=text)
    except ScenarioError as e:
        return f"`{text}`: not a valid scenario text: {e}"
    return None


def heading_anchors(text):
    """GitHub's anchors of the Markdown headings in ``text``."""
    anchors = set()
    for heading in re.findall(r"^#+\s+(.*)$", text, re.MULTILINE):
        slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
        anchors.add(slug)
    return anchors


def readme_problems(text, *, root=ROOT, parser=None, checkout=None):
    """Everything in the README ``text`` that names what does not exist,
    one line each."""
    parser = parser or make_parser()
    checkout = checkout or Checkout(root)
    code, spans = split_readme(text)
    problems = []
    for line in code:
        words = line.split()
        synopsis = bool(words[:1] == ["coop"] and "[" in line)
        problems += check_command(words, parser, checkout, synopsis=synopsis)
        for word in words[: words.index("#") if "#" in words else len(words)]:
            problems.append(check_path(word, checkout))
    for span in spans:
        words = span.split()
        if len(words) == 1:
            problems.append(check_path(span, checkout))
        problems += check_command(words, parser, checkout)
        problems.append(check_scenario_text(span))
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"^[a-z]+:", target):
            continue  # http:, mailto:
        path, _, anchor = target.partition("#")
        if path and not (root / path).exists():
            problems.append(f"link ({target}): no such file")
        elif not path and anchor not in heading_anchors(text):
            problems.append(f"link ({target}): no such heading")
    return [p for p in problems if p]


@pytest.fixture(scope="module")
def checkout():
    return Checkout(ROOT)


def test_the_readme_names_only_what_exists(checkout):
    problems = readme_problems((ROOT / "README.md").read_text(), checkout=checkout)
    assert problems == [], "README.md is stale:\n" + "\n".join(problems)


GOOD = """
Named scenarios live in `diagrams/scenarios/` ([docs](docs/README.md), [up](#set-up)); `grasp.py`,
`stability*.py`, `summary.json`, `figures/*.png`, `out/anything/`, `lyapunov.V`, `--meshcat`.

## Set-up

```
coop stability [scenario options] [--pose X Z THETA | --trajectory [N] | --grid NX NZ]
               [--extent DX DZ] [--drake | --no-drake] [--finite-difference]
coop simulate --scenario choi_closed --duration 3 --out out/x   # a comment --not-an-option
coop compare --variants sensorless adaptive
coop sweep --study studies/hold_mass_damping.yaml
```

`coop simulate --scenario choi_closed | choi_open`, `python -m benchmarks.stability_grid --drake`, `make demo`,
`--scenario-text "{object: {mass: 0.1}}"`, `{sensors: {wrench_bias: {arm_a: [0.05, 0, 0]}}}`.
"""


def test_the_checker_passes_what_exists(checkout):
    assert readme_problems(GOOD, checkout=checkout) == []


@pytest.mark.parametrize("text, problem", [
    ("See `docs/missing.md`.", "`docs/missing.md`: no such path"),
    ("See `diagrams/scenarios/nothing.yaml`.", "`diagrams/scenarios/nothing.yaml`: no such path"),
    ("Writes `sumary.json`.", "`sumary.json`: neither a file of the checkout nor one the code writes"),
    ("See [the notes](docs/missing.md).", "link (docs/missing.md): no such file"),
    ("See [below](#no-such-heading).", "link (#no-such-heading): no such heading"),
    ("Run `coop simulat`.", "`coop simulat`: no such subcommand"),
    ("```\ncoop simulate --durration 3\n```", "`coop simulate --durration`: not an option of coop simulate"),
    ("```\ncoop sweep --study studies/nothing.yaml\n```", "`studies/nothing.yaml`: no such path"),
    ("Run `coop simulate --scenario choi_closed | choi_clsoed`.", "`--scenario choi_clsoed`: no such scenario"),
    ("```\ncoop compare --variants sensorless magic\n```", "`--variants magic`: no such Kawasaki variant"),
    ("```\ncoop bench     [--quick]\n```", "`coop bench [--quick]`: the synopsis leaves out --out, --duration"),
    ("```\ncoop sweep --study FILE\n           [--workers N]\n```",
     "`coop sweep --study FILE [--workers N]`: the synopsis leaves out --scheduler, --out"),
    ("Pass `--no-such-flag`.", "`--no-such-flag`: no coop subcommand takes it"),
    ("Run `python -m benchmarks.nothing`.", "`python -m benchmarks.nothing`: no such module"),
    ("Run `make nothing`.", "`make nothing`: no such target"),
    ("Set `{controller: {kawasaki: {robust: {type: none}}}, sensors: {wrench_bais: {all: [0, 0, 0]}}}`.",
     "`{controller: {kawasaki: {robust: {type: none}}}, sensors: {wrench_bais"),
    ("Try `--scenario-text \"{controller: {hold: {arm_damping: [1, 1, 1]}}}\"`.",
     "`{controller: {hold: {arm_damping: [1, 1, 1]}}}`: not a valid scenario text"),
])
def test_the_checker_finds_what_does_not_exist(checkout, text, problem):
    problems = readme_problems(text, checkout=checkout)
    assert any(p.startswith(problem) for p in problems), problems
