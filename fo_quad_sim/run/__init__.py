"""Closed loops in-process: one run (:mod:`.runner`), many at once (:mod:`.batch`), metrics."""
