#!/usr/bin/env python3
"""scripts/install-deps.sh's package list against what the build and the tests use.

A package the build or a test needs but the list leaves out works on every machine that
happens to have it and fails on a bare one (FuzzBuild without libomp-dev was one). So
this test gathers, on this machine, the files the build and the tests really use, finds
each one's Debian package with dpkg, and requires that package to be one the list
installs: listed, or pulled in by a listed one (Depends, Pre-Depends or Recommends, which
apt installs by default), or part of every Debian system (Essential or Priority
required). What is gathered, with nothing named by hand:

- the build: every file path CMake found (CMakeCache.txt: compilers, libraries, include
  and package directories, programs such as ccache and clang++), and the shared libraries
  the built binaries link (ldd);
- the tests: the program each ctest test runs (ctest --show-only=json-v1), the
  interpreter of each script among them (its #! line), and the programs those scripts
  and the test sources require by name: `command -v NAME`, a `for tool in ...; do
  command -v` list, `find_program(VAR NAME)`, a literal /usr/bin/NAME or /usr/sbin/NAME.

usage: install_deps_test.py SOURCE_DIR BUILD_DIR GRANUDAMP_BINARY [TEST_BINARY...]
                            [--cache TESTS_BUILD_DIR...]
"""
import json
import os
import re
import shutil
import subprocess
import sys
import unittest

SOURCE, BUILD = sys.argv[1], sys.argv[2]
# After --cache: other build folders whose CMakeCache.txt belongs to the tests (FuzzBuild's
# clang build, where OpenMP for clang++ is libomp).
_rest = sys.argv[3:]
BINARIES = _rest[: _rest.index("--cache")] if "--cache" in _rest else _rest
TEST_CACHES = _rest[_rest.index("--cache") + 1 :] if "--cache" in _rest else []


def run(*command):
    return subprocess.run(command, check=True, capture_output=True, text=True).stdout


def listed(*options):
    return run(os.path.join(SOURCE, "scripts", "install-deps.sh"), *options, "--list").split()


def installed_packages():
    """name -> (essential or required, [dependency names], [provided names])."""
    fields = "${Package}\t${Essential}\t${Priority}\t${Depends}, ${Pre-Depends}, ${Recommends}\t${Provides}\t${db:Status-Abbrev}\n"
    packages = {}
    for line in run("dpkg-query", "-W", "-f", fields).splitlines():
        name, essential, priority, depends, provides, status = line.split("\t")
        if not status.startswith("ii"):
            continue

        def names(text):
            out = []
            for part in re.split(r"[,|]", text):
                word = re.sub(r"\(.*?\)|\[.*?\]|<.*?>", "", part).strip().split(":")[0]
                if word:
                    out.append(word)
            return out

        packages[name] = (essential == "yes" or priority == "required", names(depends), names(provides))
    return packages


def closure(roots, packages):
    """Every installed package the roots bring in, virtual names through their providers."""
    providers = {}
    for name, (_, _, provides) in packages.items():
        for virtual in provides:
            providers.setdefault(virtual, []).append(name)
    seen, todo = set(), list(roots)
    while todo:
        name = todo.pop()
        for real in [name] + providers.get(name, []):
            if real in seen or real not in packages:
                continue
            seen.add(real)
            todo.extend(packages[real][1])
    return seen


def file_owners():
    """path -> package, from dpkg's file lists (one read, not a dpkg-query -S per path)."""
    owners = {}
    info = "/var/lib/dpkg/info"
    for name in os.listdir(info):
        if not name.endswith(".list"):
            continue
        package = name[: -len(".list")].split(":")[0]
        with open(os.path.join(info, name), errors="replace") as f:
            for line in f:
                owners.setdefault(line.rstrip("\n"), package)
    return owners


OWNERS = file_owners()


def owner(path):
    """The package holding `path` (dpkg may know it under /lib or /usr/lib), or None."""
    real = os.path.realpath(path)
    for p in (path, real):
        for candidate in (p, p[4:] if p.startswith("/usr/") else "/usr" + p):
            if candidate in OWNERS:
                return OWNERS[candidate]
    return None


# The binary tools CMake looks up beside the compiler, taking a clang build's llvm-ar or
# ld.lld where they happen to be installed and binutils' otherwise: found, not needed.
CMAKE_PROBED_TOOLS = {"CMAKE_AR", "CMAKE_RANLIB", "CMAKE_NM", "CMAKE_OBJCOPY", "CMAKE_OBJDUMP",
                      "CMAKE_READELF", "CMAKE_STRIP", "CMAKE_ADDR2LINE", "CMAKE_DLLTOOL",
                      "CMAKE_LINKER", "CMAKE_MT", "CMAKE_TAPI"}


def cache_paths(folder, tests_own, for_tests):
    """(path, where, for_tests) for each system file in folder/CMakeCache.txt."""
    uses = []
    with open(os.path.join(folder, "CMakeCache.txt")) as cache:
        for line in cache:
            match = re.match(r"([A-Za-z0-9_.+-]+):(FILEPATH|PATH|STRING)=(/\S+)$", line.strip())
            if not match or match.group(3).startswith((SOURCE, BUILD, folder)):
                continue
            name, value = match.group(1), match.group(3)
            if match.group(2) == "STRING" and not name.endswith(("_LIBRARY", "_DIR")):
                continue
            if name.startswith("CMAKE_INSTALL") or value in ("/usr", "/usr/local"):
                continue  # where to install, not a file that is used
            if name in CMAKE_PROBED_TOOLS or name.startswith(("CMAKE_CXX_COMPILER_AR", "CMAKE_CXX_COMPILER_RANLIB", "CMAKE_C_COMPILER_AR", "CMAKE_C_COMPILER_RANLIB")):
                continue
            if os.path.exists(value):
                where = os.path.relpath(os.path.join(folder, "CMakeCache.txt"), SOURCE) + " " + name
                uses.append((value, where, for_tests or name in tests_own))
    return uses


def build_paths():
    """(path, where, for_tests) for each system file CMake found and each library a binary
    links. A cache entry the tests' CMakeLists.txt makes (find_program there: clang++ for
    the fuzz build) and the libraries of a binary other than the first (the test binaries)
    belong to the tests; the rest to the build of granudamp itself."""
    with open(os.path.join(SOURCE, "tests", "CMakeLists.txt")) as f:
        tests_own = set(re.findall(r"find_program\((\w+)", f.read()))
    uses = []
    for folder in [BUILD] + TEST_CACHES:
        if folder == BUILD or os.path.isfile(os.path.join(folder, "CMakeCache.txt")):
            uses += cache_paths(folder, tests_own, folder != BUILD)
    for i, binary in enumerate(BINARIES):
        for line in run("ldd", binary).splitlines():
            parts = line.split()
            if len(parts) >= 3 and parts[1] == "=>" and parts[2].startswith("/"):
                uses.append((parts[2], "ldd " + os.path.basename(binary), i > 0))
    return uses


SHELL_WORDS = {"true", "false", "echo", "printf", "test", "exit", "then", "do", "done", "fi"}


def required_programs(text):
    """Programs a script or source requires by name (the module docstring's forms)."""
    names = set(re.findall(r"command -v \"?([A-Za-z0-9+._-]+)", text))
    for words in re.findall(r"for \w+ in ([A-Za-z0-9+._ -]+); do\s*\n?\s*command -v", text):
        names.update(words.split())
    names.update(re.findall(r"find_program\(\w+ ([A-Za-z0-9+._-]+)", text))
    names.update(re.findall(r"['\"(\s]/usr/s?bin/([A-Za-z0-9+._-]+)", text))
    return {n for n in names if n not in SHELL_WORDS and not n.startswith("$")}


def test_paths():
    """(path, where) for each program the ctest tests run or require."""
    tests = json.loads(run("ctest", "--test-dir", BUILD, "--show-only=json-v1"))["tests"]
    uses, scripts = [], set()
    for test in tests:
        command = test.get("command") or []
        if not command:
            continue
        program = command[0]
        where = "ctest " + test["name"]
        uses.append((program, where))
        for argument in command[1:2]:  # python3 SCRIPT, bash SCRIPT
            if argument.startswith(SOURCE) and os.path.isfile(argument):
                scripts.add(argument)
        if program.startswith(SOURCE) and os.path.isfile(program):
            scripts.add(program)
    # The scripts they run, and the scripts those name (scripts/slurm-up.sh, docker/...).
    for script in sorted(scripts):
        with open(script, errors="replace") as f:
            for relative in re.findall(r"\b((?:scripts|docker|bench|tests)/[A-Za-z0-9_./-]+\.sh)\b", f.read()):
                path = os.path.join(SOURCE, relative)
                if os.path.isfile(path):
                    scripts.add(path)
    sources = set(scripts)
    for folder in ("tests",):
        for root, _, files in os.walk(os.path.join(SOURCE, folder)):
            if "node_modules" in root:
                continue
            for name in files:
                if name.endswith((".cpp", ".hpp", ".js", ".sh", ".py", ".txt")):
                    sources.add(os.path.join(root, name))
    sources.discard(os.path.abspath(__file__))  # its own docstring names the forms
    for source in sorted(sources):
        with open(source, errors="replace") as f:
            text = f.read()
        where = os.path.relpath(source, SOURCE)
        if source in scripts and text.startswith("#!"):
            interpreter = text.split("\n", 1)[0][2:].split()
            if interpreter[0].endswith("/env") and len(interpreter) > 1:
                interpreter = interpreter[1:]
            uses.append((interpreter[0], where + " (#!)"))
        for name in sorted(required_programs(text)):
            uses.append((name, where))
    return uses


def resolve(program):
    if os.path.isabs(program):
        return program if os.path.exists(program) else None
    found = shutil.which(program)
    if found is None:
        for folder in ("/usr/sbin", "/sbin"):
            if os.path.exists(os.path.join(folder, program)):
                return os.path.join(folder, program)
    return found


class InstallDepsList(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.packages = installed_packages()
        base = {n for n, (basic, _, _) in cls.packages.items() if basic}
        cls.everything = closure(listed(), cls.packages) | closure(base, cls.packages)
        cls.build_only = closure(listed("--build"), cls.packages) | closure(base, cls.packages)

    def check(self, uses, installs, what):
        missing = []
        for path, where in uses:
            resolved = resolve(path)
            if resolved is None:
                missing.append(f"{path} ({where}) is not on this machine, so its package is unknown")
                continue
            package = owner(resolved)
            if package is None:
                continue  # not a packaged file (built here, or under /usr/local): not apt's
            if package not in installs:
                missing.append(f"{resolved} ({where}) is in package {package}, which "
                               f"install-deps.sh{what} neither lists nor pulls in")
        self.assertEqual(missing, [], "\n" + "\n".join(missing))

    def test_the_build_uses_only_what_the_build_list_installs(self):
        uses = build_paths()
        self.assertGreater(len(uses), 10, "CMakeCache.txt and ldd gave (nearly) nothing")
        self.check([(p, w) for p, w, for_tests in uses if not for_tests], self.build_only, " --build")
        self.check([(p, w) for p, w, for_tests in uses if for_tests], self.everything, "")

    def test_the_tests_use_only_what_the_full_list_installs(self):
        uses = test_paths()
        names = {os.path.basename(p) for p, _ in uses}
        # A few the suite is known to start, as a check that the gathering works at all.
        for program in ("python3", "chromium", "clang++"):
            self.assertIn(program, names, "the gathering missed " + program)
        self.check(uses, self.everything, "")

    def test_every_listed_package_exists_in_this_machines_archive(self):
        unknown = []
        for package in listed():
            if package in self.packages:
                continue
            if subprocess.run(["apt-cache", "show", package], capture_output=True).returncode != 0:
                unknown.append(package)
        self.assertEqual(unknown, [], "install-deps.sh lists packages apt does not know")


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
