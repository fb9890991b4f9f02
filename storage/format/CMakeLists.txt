# Session directories and the chunk codec (owned by the format work; sources added there).
