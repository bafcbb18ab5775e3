// Every Tandem program's command line ends the same way: --help exits 0, a usage error prints
// "<program>: <what is wrong>" and a pointer to --help and exits 2 (the Python tools' code for
// it too), instead of CLI11's own codes (106 for a missing option, 105 for an extra argument
// ...), which differed per program.
#pragma once

#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>
#include <optional>

namespace tandem::cli {

/// Parses argv into `app`. nullopt: go on; otherwise the code to exit with now (0 after --help
/// or --version, 2 after a usage error, which has been printed on stderr).
inline std::optional<int> parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return std::nullopt;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    const std::string program = argc > 0 ? std::filesystem::path(argv[0]).filename().string() : "tandem";
    std::cerr << program << ": " << e.what() << "\nRun with --help for more information.\n";
    return 2;
  }
}

}  // namespace tandem::cli
