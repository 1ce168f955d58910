// bulge serve [--project DIR] [--port N] [--host H] [--open]: the browser
// Bulge Definitions Lister and Section editor over one project.
#include <unistd.h>

#include <cstdlib>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "bulgekit/project.h"
#include "bulgekit/server.h"
#include "command.h"
#include "project_options.h"

namespace bulge {
namespace {

struct ServeOptions {
  std::string project;
  int port = 0;
  std::string host = "127.0.0.1";
  bool open = false;
};

// xdg-open is optional: a headless machine just prints the URL.
void openInBrowser(const std::string& url) {
  if (std::system("command -v xdg-open >/dev/null 2>&1") != 0) {
    std::cerr << "bulge: xdg-open is not installed; open the URL yourself\n";
    return;
  }
  const pid_t child = fork();
  if (child == 0) {
    execlp("xdg-open", "xdg-open", url.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
}

int runServe(const ServeOptions& options) {
  bulgekit::ProjectQuery query;
  if (!options.project.empty()) query.project_dir = options.project;
  const bulgekit::ProjectLookup lookup = bulgekit::findProject(query);
  if (!lookup.ok()) {
    printError(bulgekit::firstErrorMessage(lookup.diagnostics));
    return kExitUsage;
  }
  if (!recoverProjectAt(lookup.project->root)) return kExitUsage;
  bulgekit::ServerOptions server;
  server.project_root = lookup.project->root;
  server.host = options.host;
  server.port = options.port;
  return bulgekit::runServer(
      server,
      [&](const std::string& url) {
        // The URL goes to stdout alone on its line, so scripts can read it.
        std::cout << "Serving " << lookup.project->root.string() << "; open\n" << url << std::endl;
        std::cerr << "bulge: press Ctrl-C to stop\n";
        if (options.open) openInBrowser(url);
      },
      [](const std::string& message) { printError(message); });
}

void setupServe(CLI::App& app) {
  auto options = std::make_shared<ServeOptions>();
  CLI::App* command =
      app.add_subcommand("serve", "Serve the browser Lister and Section editor for a project");
  command->footer(
      "Prints the URL to open, with its session token. Only this machine can connect unless\n"
      "--host says otherwise; every API call needs the token. See docs/serve.md.\n\n"
      "Example:\n  bulge serve --project ~/arm_project --open");
  command->add_option("--project", options->project, "The project folder (holds misc_data/)");
  command->add_option("--port", options->port, "The port; 0 picks a free one")
      ->check(CLI::Range(0, 65535));
  command->add_option("--host", options->host, "The address to listen on")->capture_default_str();
  command->add_flag("--open", options->open, "Open the URL with xdg-open");
  command->callback([options] { exitCode() = runServe(*options); });
}

BULGE_COMMAND(200, setupServe);

}  // namespace
}  // namespace bulge
