"""The simulation's nodes: ``plant``, ``reference``, ``recorder``, and bag replay."""
