"""What a subcommand module provides: its options and the function that runs it."""

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Subcommand:
    configure: Callable  # configure(argparse.ArgumentParser) -> None
    run: Callable  # run(argparse.Namespace) -> int (the exit code)
    description: str = ""
