"""tandem deploy image: build the container images that deploy/compose.yaml runs.

No registry is reachable from the machines Tandem is built on, so every image is made here:

1. localhost/debian-base:12 -- `debootstrap --variant=minbase bookworm` from the machine's own
   Debian mirror, imported with `podman import` (skipped when it exists, unless --rebuild-base);
2. localhost/tandem:latest -- deploy/Containerfile on that base: the executables and bus
   plugins of the build directory, config/ and scenarios/, and the Debian runtime packages
   that own the shared libraries they link (found with ldd and dpkg -S).

Copying the host's build instead of compiling inside the image keeps an image build at about
a minute instead of a full C++ build on two cores; it is sound because the host and the image
are the same Debian release with the same packages. Every podman command runs with
CONTAINERS_CONF=deploy/containers.conf (runc, ulimits: the host settings podman needs here)."""

import glob
import os
import re
import shutil
import subprocess
import tempfile
import time

from . import paths
from .command import Subcommand
from .errors import RunFailure, UsageError

BASE_IMAGE = "localhost/debian-base:12"
IMAGE = "localhost/tandem:latest"
SUITE = "bookworm"
TOOLS = {"podman": "podman", "debootstrap": "debootstrap", "runc": "runc"}

DESCRIPTION = """\
tandem deploy image [--build DIR] [--rebuild-base] [--mirror URL]
tandem deploy down [--compose FILE] [-p PROJECT]

Build the images of deploy/compose.yaml locally: the Debian 12 base image with debootstrap
(unless it exists) and localhost/tandem:latest from the build directory's executables
(build the project first). Needs root and `tools/install-deps.sh --with compose`.
Podman runs with CONTAINERS_CONF=deploy/containers.conf. Then:
  export CONTAINERS_CONF=$PWD/deploy/containers.conf TANDEM_SCENARIO=/opt/tandem/scenarios/paper-mission.yaml
  podman-compose -f deploy/compose.yaml up -d
  ...
  tandem deploy down    # podman-compose down, and the network podman-compose 1.0.3 leaves
(docs/deployment.md)."""


def configure(parser):
    parser.add_argument("what", choices=["image", "down"],
                        help="image: build the images; down: podman-compose down, then remove "
                             "the networks it leaves behind")
    parser.add_argument("--compose", metavar="FILE",
                        help="compose file for down (default: <repo>/deploy/compose.yaml)")
    parser.add_argument("-p", "--project", metavar="NAME",
                        help="compose project for down (default: the file's name, tandem)")
    parser.add_argument("--build", metavar="DIR",
                        help="build directory with bin/ and lib/ (default: the one this "
                             "tandem was invoked from, else <repo>/build)")
    parser.add_argument("--rebuild-base", action="store_true",
                        help=f"make {BASE_IMAGE} again even if it exists")
    parser.add_argument("--mirror", metavar="URL",
                        help="Debian mirror for debootstrap (default: the first Debian URI of "
                             "/etc/apt/sources.list[.d])")
    parser.add_argument("--tag", default=IMAGE, help=f"image name (default {IMAGE})")


def containers_env():
    return {**os.environ,
            "CONTAINERS_CONF": os.path.join(paths.REPO_DIR, "deploy", "containers.conf")}


def _run(argv, what, **kwargs):
    print(f"tandem deploy: {what}: {' '.join(argv)}", flush=True)
    done = subprocess.run(argv, env=containers_env(), **kwargs)
    if done.returncode != 0:
        raise RunFailure(f"{what} failed (exit code {done.returncode}): {' '.join(argv)}")
    return done


def run(args):
    if args.what == "down":
        return down(args)
    for tool in TOOLS.values():
        if shutil.which(tool) is None:
            raise UsageError(f"{tool} not found: install the container tools with "
                             f"tools/install-deps.sh --with compose")
    if os.geteuid() != 0:
        raise UsageError("tandem deploy image needs root (debootstrap, and the compose runs "
                         "use rootful podman)")
    build = _build_dir(args)
    started = time.monotonic()
    exists = subprocess.run(["podman", "image", "exists", BASE_IMAGE],
                            env=containers_env()).returncode == 0
    if args.rebuild_base or not exists:
        make_base_image(args.mirror or default_mirror())
    else:
        print(f"tandem deploy: {BASE_IMAGE} exists (--rebuild-base makes it again)")
    build_image(build, args.tag)
    print(f"tandem deploy: {args.tag} built in {time.monotonic() - started:.0f} s")
    return 0


def down(args):
    """podman-compose 1.0.3's `down` removes the containers but leaves the project's network;
    this removes both, and checks that nothing of the project is left."""
    compose_file = os.path.abspath(args.compose or paths.default_compose())
    project = args.project
    if project is None:
        from .compose import read_yaml
        project = (read_yaml(compose_file) or {}).get("name") or "tandem"
    if shutil.which("podman-compose") is None:
        raise UsageError("podman-compose not found: tools/install-deps.sh --with compose")
    label = f"label=io.podman.compose.project={project}"
    # podman-compose interpolates the whole file even for `down`, and the file requires a
    # scenario: any value does to take the project down.
    os.environ.setdefault("TANDEM_SCENARIO", "/opt/tandem/scenarios/hover.yaml")
    _run(["podman-compose", "-f", compose_file, "-p", project, "down"], "podman-compose down")
    for kind in ("container", "network"):
        listed = subprocess.run(["podman", kind, "ls", "-a", "-q", "--filter", label]
                                if kind == "container" else
                                ["podman", kind, "ls", "-q", "--filter", label],
                                capture_output=True, text=True, env=containers_env()).stdout.split()
        if listed:
            _run(["podman", kind, "rm", "-f", *listed], f"podman {kind} rm")
    left = [name for kind in ("container", "network") for name in subprocess.run(
        ["podman", kind, "ls", "-q", "--filter", label] + (["-a"] if kind == "container" else []),
        capture_output=True, text=True, env=containers_env()).stdout.split()]
    if left:
        raise RunFailure(f"project {project!r}: still there after down: {' '.join(left)}")
    print(f"tandem deploy: project {project!r} is down: no container, no network left")
    return 0


def _build_dir(args):
    if args.build:
        build = os.path.abspath(args.build)
    else:
        invoked = os.path.dirname(os.path.dirname(os.path.abspath(args.invoked_as)))
        build = invoked if os.path.isdir(os.path.join(invoked, "lib")) else os.path.join(
            paths.REPO_DIR, "build")
    if not glob.glob(os.path.join(build, "bin", "tandem-plant")):
        raise UsageError(f"--build {build!r}: no bin/tandem-plant: build the project first "
                         f"(cmake --build build)")
    return build


def default_mirror():
    """The first Debian archive URI apt uses on this machine (not the security one)."""
    uris = []
    for path in sorted(glob.glob("/etc/apt/sources.list.d/*.sources")):
        with open(path, encoding="utf-8") as handle:
            uris += re.findall(r"^URIs:\s*(\S+)", handle.read(), re.MULTILINE)
    if os.path.exists("/etc/apt/sources.list"):
        with open("/etc/apt/sources.list", encoding="utf-8") as handle:
            uris += re.findall(r"^deb\s+(?:\[[^\]]*\]\s+)?(\S+)", handle.read(), re.MULTILINE)
    for uri in uris:
        if "security" not in uri:
            return uri
    raise UsageError("no Debian mirror found in /etc/apt/sources.list[.d]: give --mirror URL")


def make_base_image(mirror):
    rootfs = tempfile.mkdtemp(prefix="tandem-rootfs-", dir="/var/tmp")
    try:
        _run(["debootstrap", "--variant=minbase", SUITE, rootfs, mirror],
             "debootstrap", stdout=subprocess.DEVNULL)
        tar = subprocess.Popen(["tar", "-C", rootfs, "-c", "."], stdout=subprocess.PIPE)
        try:
            _run(["podman", "import", "-", BASE_IMAGE], "podman import", stdin=tar.stdout,
                 stdout=subprocess.DEVNULL)
        finally:
            tar.stdout.close()
            tar.wait()
    finally:
        shutil.rmtree(rootfs, ignore_errors=True)


def build_image(build, tag):
    with tempfile.TemporaryDirectory(prefix="tandem-image-") as context:
        for name in ("bin", "lib"):
            os.makedirs(os.path.join(context, name))
        elves = []
        for path in sorted(glob.glob(os.path.join(build, "bin", "tandem-*"))):
            if os.path.isfile(path) and not os.path.islink(path) and _is_elf(path):
                elves.append(shutil.copy2(path, os.path.join(context, "bin")))
        for path in sorted(glob.glob(os.path.join(build, "lib", "*.so*"))):
            elves.append(shutil.copy2(path, os.path.join(context, "lib")))
        for name in ("config", "scenarios"):
            shutil.copytree(os.path.join(paths.REPO_DIR, name), os.path.join(context, name))
        packages = runtime_packages(elves, own_dir=os.path.join(context, "lib"))
        with open(os.path.join(context, "packages.txt"), "w", encoding="utf-8") as handle:
            handle.write("\n".join(packages) + "\n")
        print(f"tandem deploy: {len(elves)} binaries; runtime packages: {' '.join(packages)}")
        _run(["podman", "build", "--pull=never", "-f",
              os.path.join(paths.REPO_DIR, "deploy", "Containerfile"), "-t", tag, context],
             "podman build")


def _is_elf(path):
    with open(path, "rb") as handle:
        return handle.read(4) == b"\x7fELF"


def runtime_packages(binaries, own_dir):
    """The Debian packages owning every shared library the binaries load (but their own)."""
    libraries = set()
    for binary in binaries:
        out = subprocess.run(["ldd", binary], capture_output=True, text=True,
                             env={**os.environ, "LD_LIBRARY_PATH": own_dir}).stdout
        for line in out.splitlines():
            match = re.search(r"=>\s+(/\S+)", line) or re.match(r"\s*(/\S+)\s+\(", line)
            if match and not match.group(1).startswith(own_dir):
                libraries.add(match.group(1))
    candidates = {library: _names(library) for library in libraries}
    # One dpkg query for all of them: dpkg -S costs about a second per call on a busy machine.
    query = sorted({name for names in candidates.values() for name in names})
    out = subprocess.run(["dpkg", "-S", *query], capture_output=True, text=True).stdout
    owner = {}
    for line in out.splitlines():
        package, sep, path = line.rpartition(": ")
        if sep:
            owner[path.strip()] = package.split(",")[0].split(":")[0].strip()
    packages = set()
    for library in sorted(libraries):
        found = next((owner[name] for name in candidates[library] if name in owner), None)
        if found is None:
            raise RunFailure(f"no Debian package owns {library} (needed by the executables): "
                             f"the image could not provide it")
        packages.add(found)
    return sorted(packages)


def _names(path):
    """The names dpkg may know a library by (merged /usr: with and without the /usr prefix)."""
    names = {path, os.path.realpath(path)}
    for name in list(names):
        names.add(name[4:] if name.startswith("/usr/") else "/usr" + name)
    return sorted(names)


COMMAND = Subcommand(configure=configure, run=run, description=DESCRIPTION)
