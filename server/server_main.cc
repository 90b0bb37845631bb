// gaitopt-server: the long-lived optimisation daemon. Holds studies and their whole trial history in
// SQLite and hands out gait proposals over DDS until SIGINT or SIGTERM.
#include <malloc.h>
#include <spdlog/spdlog.h>

#include <iostream>

#include "program/program.h"
#include "server/service.h"

int main(int argc, char** argv) {
  CLI::App app{"gaitopt-server: holds gait-optimisation studies in SQLite and hands out trials over DDS"};
  gaitopt::program::ProgramOptions program;
  gaitopt::server::ServiceOptions options;
  app.add_option("--db", options.db_path, "SQLite database file (created when missing)")->required();
  gaitopt::program::AddProgramOptions(app, &program);
  if (int status = gaitopt::program::ParseCommandLine(app, argc, argv); status >= 0) return status;
  gaitopt::program::SetupLogging("gaitopt-server", program.log_level);
  // A posterior's matrices and snapshot buffers (many MB over a large grid) come and go with every
  // model update. A fixed mmap threshold gives each one back to the system when freed; glibc's default
  // threshold grows with the largest block freed, after which they stay in the heap, fragmented, and the
  // server's RSS creeps up. Fixing it also fixes the trim threshold, which is set as glibc's dynamic rule
  // would (twice the mmap threshold): at its default 128 KiB every round of results would give the heap's
  // top back and fault it in again.
  mallopt(M_MMAP_THRESHOLD, 4 << 20);
  mallopt(M_TRIM_THRESHOLD, 8 << 20);
  gaitopt::program::InstallStopSignals();
  options.domain_id = program.domain_id;
  options.dds_config = program.dds_config;
  try {
    gaitopt::Result<std::unique_ptr<gaitopt::server::Service>> service = gaitopt::server::Service::Start(options);
    if (!service.ok()) {
      std::cerr << "gaitopt-server: " << service.message() << "\n";
      return 1;
    }
    spdlog::info("database {}", options.db_path);
    (*service)->Run(gaitopt::program::StopRequested());
  } catch (const std::exception& error) {
    std::cerr << "gaitopt-server: " << error.what() << "\n";
    return 1;
  }
  return 0;
}
