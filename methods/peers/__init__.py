"""Independent peers: planners that share nothing with the G2CBS avoidance strategy.

* ``methods.peers.ompl``: OMPL's asymptotically optimal sampling-based planners (RRT*, BIT*, Informed RRT*,
  FMT*) in a Dubins state space (methods ``ompl-rrtstar``, ``ompl-bitstar``);
* ``methods.peers.clothoid``: a G2 clothoid detour fitted with pyclothoids (method ``clothoid-g2``).

Both plan only the avoidance windows of the route (``methods.peers.route``) and keep the rest of the route,
smoothed by G2CBS, as the other methods do. Their third-party packages (``ompl``, ``pyclothoids``) are
imported when a method is set up, never by ``import methods``; a missing one makes the method report
``error`` with the install command.
"""
