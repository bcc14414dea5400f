"""Python client of astroconv-server (astroconv.v1.ConvergencePredictor), for survey planning:
which fibre-positioner robots of a proposed target-to-fibre assignment will reach their targets,
without running the coordination planner; ranking candidates; and the planner loop (optimize).

    import numpy as np
    import astroconv_client as ac

    with ac.Client("localhost:50051") as c:
        info = c.info()
        x, y, parity = ac.random_targets(info, random.Random(1))
        p = c.predict(x, y, parity)                 # p.probability, p.converges, p.rate
        ac.plot(p, info=info).figure.savefig("map.png")
        best = c.optimize(field, budget_ms=150)     # field: (target_id, x_mm, y_mm, priority)
        # The real wok (sdss-v-apo bundles): kaiju's {positioner_id: (alpha, beta, dest_alpha,
        # dest_beta, is_offline)} and its collision buffer.
        q = c.predict_configuration(config, info.collision_buffer_mm)

Errors are AstroconvError (InvalidArgumentError, ResourceExhaustedError, UnavailableError,
DeadlineExceededError) with the server's `code` and `details`. AsyncClient is the same API on
grpc.aio. docs/SERVING.md ("Python") has the installation.
"""

from ._client import (CLOCKWISE, COUNTER_CLOCKWISE, SERVICE, SKY, AstroconvError, AsyncClient,
                      Client, DeadlineExceededError, InvalidArgumentError, OptimizeResult,
                      Prediction, Ranked, RepairChange, ResourceExhaustedError, Tls,
                      UnavailableError, assignment_message, configuration_message,
                      configuration_targets, poses, random_targets, read_assignment_csv,
                      read_field_csv)
from ._plot import map_style, plot

__version__ = "1.0.0"

__all__ = ["CLOCKWISE", "COUNTER_CLOCKWISE", "SERVICE", "SKY", "AstroconvError", "AsyncClient",
           "Client", "DeadlineExceededError", "InvalidArgumentError", "OptimizeResult",
           "Prediction", "Ranked", "RepairChange", "ResourceExhaustedError", "Tls",
           "UnavailableError", "assignment_message", "configuration_message",
           "configuration_targets", "map_style", "plot", "poses", "random_targets", "read_assignment_csv",
           "read_field_csv"]
