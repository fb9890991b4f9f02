// storage/db/results: the pipeline worker: writing derived results (issue 7).
#include "storage/db/results.h"
