"""Where things are: the source tree (next to the real script) and the service executables
(next to the `tandem` the user invoked, e.g. <build>/bin/tandem, or $TANDEM_BIN_DIR)."""

import os

PACKAGE_DIR = os.path.dirname(os.path.realpath(__file__))
TOOLS_DIR = os.path.dirname(PACKAGE_DIR)
REPO_DIR = os.path.dirname(TOOLS_DIR)
ENTRY_SCRIPT = os.path.join(TOOLS_DIR, "tandem")


def default_compose():
    return os.path.join(REPO_DIR, "deploy", "compose.yaml")


def default_params():
    return os.path.join(REPO_DIR, "config", "default.yaml")


def scheduling_plan():
    return os.path.join(REPO_DIR, "config", "scheduling.yaml")


def bin_dir(invoked_as):
    """$TANDEM_BIN_DIR, else the directory of the path the command was invoked as.

    The invoked path is not resolved: <build>/bin/tandem is a symlink into the source tree,
    and the services live beside the link, not beside its target."""
    explicit = os.environ.get("TANDEM_BIN_DIR")
    if explicit:
        return os.path.abspath(explicit)
    return os.path.dirname(os.path.abspath(invoked_as))


def program(name):
    """A built program, e.g. tandem-record-derive: in $TANDEM_BIN_DIR, beside the `tandem` that
    was invoked (<build>/bin/tandem), in $TANDEM_BUILD_DIR/bin, or in <repo>/build/bin."""
    import sys
    candidates = [os.environ.get("TANDEM_BIN_DIR"), os.path.dirname(os.path.abspath(sys.argv[0] or ".")),
                  os.environ.get("TANDEM_BUILD_DIR") and os.path.join(os.environ["TANDEM_BUILD_DIR"], "bin"),
                  os.path.join(REPO_DIR, "build", "bin")]
    for directory in candidates:
        if directory and os.access(os.path.join(directory, name), os.X_OK):
            return os.path.join(directory, name)
    return None


def state_root():
    return os.path.join("/tmp", f"tandem-{os.getuid()}")


def state_dir(project, domain):
    """$TANDEM_STATE_DIR, else /tmp/tandem-$UID/<project>-<domain>."""
    explicit = os.environ.get("TANDEM_STATE_DIR")
    if explicit:
        return os.path.abspath(explicit)
    return os.path.join(state_root(), f"{project}-{domain}")


def source_commit():
    """The commit of the source tree the tools run from ("<hash>", "<hash>-dirty" with
    uncommitted changes), or None outside a git checkout."""
    import subprocess
    try:
        head = subprocess.run(["git", "-C", REPO_DIR, "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", REPO_DIR, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None
