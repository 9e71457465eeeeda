// The stock shader library (shaders/lib), embedded in the binary at build time.
#pragma once

#include "shaders/lang/source.h"

namespace relief::lang {

/// The stock include files (shaders/lib/*.h) by base name, e.g. "relief.h".
/// This is the include set for a shader that ships no files of its own.
const VirtualFiles& stock_library();

/// The stock shaders (shaders/lib/*.sl) by base name, e.g. "wave.sl".
const VirtualFiles& stock_shaders();

/// The include set for a job: the stock library plus the job's own files. A
/// job file with the same name as a stock header does not replace it.
inline VirtualFiles include_set(const VirtualFiles& job_files) {
  VirtualFiles all = stock_library();
  all.insert(job_files.begin(), job_files.end());
  return all;
}

}  // namespace relief::lang
