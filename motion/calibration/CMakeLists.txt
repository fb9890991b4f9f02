# sources: target_sources(ambulo_motion PRIVATE ...)
