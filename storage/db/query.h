// storage/db/query: the query API: reading derived results for dashboards (issue 7).
#pragma once
