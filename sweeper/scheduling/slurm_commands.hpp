#pragma once
// The Slurm commands the owner runs (sbatch, squeue, scancel), as child processes with
// their output read back: no shell between, so no word of a setting is re-split.
#include <string>
#include <vector>

namespace granudamp::sweeper::slurm {

struct CommandOutput {
  int exit_code = -1;  // 127: the command could not be started
  std::string output;  // stdout and stderr together
};
CommandOutput run_command(const std::vector<std::string>& argv);

}  // namespace granudamp::sweeper::slurm
