// The VTK XML series as the preprocessor's StepSource: which variables it holds, and the whole
// run from a `.pvd` to a store.
#pragma once

#include <string>
#include <vector>

#include "import/vtk_series.h"
#include "preprocess/preprocess.h"

namespace hv {

// The variables of a series given the import options: the scalar fields (and the requested
// magnitudes), or exactly `fields` when given (Error(usage) naming one that does not exist).
std::vector<PreprocessVariable> select_variables(const Series& series,
                                                 const ImportOptions& options);
// The same over the fields of any source (`source` names it in messages): blanking fields
// only when `fields` names them.
std::vector<PreprocessVariable> select_variables(const std::vector<FieldInfo>& infos,
                                                 const std::string& source,
                                                 const ImportOptions& options);

// The store of the series options.series_path (options.steps selects source steps, options.import
// the arrays). Throws Error(invalid_input) naming the file for bad input, Error(usage) for
// an existing store without --force/--resume; on failure no temporary file is left, finished
// chunks stay for --resume, and no manifest is written.
PreprocessReport preprocess_series(const PreprocessOptions& options);

}  // namespace hv
