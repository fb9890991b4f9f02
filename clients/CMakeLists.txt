# populated by later commits
