// storage/db/results: the pipeline worker: writing derived results (issue 7).
#pragma once
