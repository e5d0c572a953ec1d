"""Optimisers on the batched rollout: the paper's GA (`ga`), one generation as one device call
(`engine`), the search loop with its outputs and exact resume (`search`, `checkpoint`), floor
sweeps (`sweep`), and the batch split over devices (`sharding`)."""
