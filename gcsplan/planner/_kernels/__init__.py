"""The compiled kernels of the planner (numba, nopython), one module per family; this module
re-exports the entry points called from outside the package.

Pure functions on floats, arrays and the small NamedTuples of :mod:`.scene`: no I/O, no globals, no
Python objects. The public planner modules (``dubins``, ``collision``, ``search``, ``optimize``,
``lower_bound``, ``infeasible``) wrap them in typed value objects.

- :mod:`.geometry`: angles, exact segment/point distance, segment bounding box;
- :mod:`.dubins`: Dubins words (Shkel & Lumelsky);
- :mod:`.polygon`: exact segment/edge distances for polygonal zones;
- :mod:`.collision`: the zone grid, its walk and the exact segment, point and Dubins-path tests;
- :mod:`.lattice`: the lattice key, children, node pool, progress slots and status codes;
- :mod:`.paper_search`: the paper's weighted A*; :mod:`.anytime`: the anytime (ARA*-style) search;
- :mod:`.tangent`: tangent graph, Dijkstra and the obstacle-aware goal bound;
- :mod:`.shortcut`: post-optimisation (shortcuts, via refinement); :mod:`.trap`: infeasibility proofs.

Every kernel is compiled with :func:`._cache.jit`, whose on-disk cache is keyed on the source of the
whole package (so an edit of a shared kernel can never leave a stale compiled caller).
"""

from gcsplan.planner._kernels.anytime import (
    AS_CANCELLED,
    AS_DONE,
    AS_NODE_LIMIT,
    AS_OPEN_EXHAUSTED,
    AS_STOPPED,
    anytime_search,
)
from gcsplan.planner._kernels.collision import (
    dubins_free_best,
    dubins_path_free,
    grid_build,
    line_free_lb,
    path_free_grid,
    point_free,
    point_free_grid,
    seg_free,
    seg_free_grid,
    segment_is_free,
)
from gcsplan.planner._kernels.dubins import WORD_SIGNS, dubins_len, dubins_normalise, dubins_shortest, dubins_words
from gcsplan.planner._kernels.geometry import mod2pi, segment_bbox, segment_point_distance, wrap_pi
from gcsplan.planner._kernels.lattice import (
    CT_SIZE,
    CT_STOP,
    PR_BEST_F,
    PR_CANCEL,
    PR_EXPANDED,
    PR_GENERATED,
    PR_OPEN,
    PR_SIZE,
    ST_CANCELLED,
    ST_NODE_LIMIT,
    ST_OPEN_EXHAUSTED,
    ST_SOLVED,
)
from gcsplan.planner._kernels.paper_search import weighted_astar
from gcsplan.planner._kernels.polygon import (
    GM_BASE,
    point_edge_distance,
    point_is_free_poly,
    segment_is_free_poly,
    segment_polygon_distance,
)
from gcsplan.planner._kernels.scene import GoalBound, Lattice, Scene
from gcsplan.planner._kernels.shortcut import chain_words, refine_vias, shortcut_dp
from gcsplan.planner._kernels.tangent import dijkstra, goal_bound_query, tangent_graph
from gcsplan.planner._kernels.trap import sector_covered, trap_length

__all__ = [
    "AS_CANCELLED", "AS_DONE", "AS_NODE_LIMIT", "AS_OPEN_EXHAUSTED", "AS_STOPPED", "CT_SIZE", "CT_STOP",
    "GM_BASE", "PR_BEST_F", "PR_CANCEL", "PR_EXPANDED", "PR_GENERATED", "PR_OPEN", "PR_SIZE", "ST_CANCELLED",
    "ST_NODE_LIMIT", "ST_OPEN_EXHAUSTED", "ST_SOLVED", "WORD_SIGNS", "GoalBound", "Lattice", "Scene",
    "anytime_search", "chain_words", "dijkstra", "dubins_free_best", "dubins_len", "dubins_normalise",
    "dubins_path_free", "dubins_shortest", "dubins_words", "goal_bound_query", "grid_build", "line_free_lb",
    "mod2pi", "path_free_grid", "point_edge_distance", "point_free", "point_free_grid", "point_is_free_poly",
    "refine_vias", "sector_covered", "seg_free", "seg_free_grid", "segment_bbox", "segment_is_free",
    "segment_is_free_poly", "segment_point_distance", "segment_polygon_distance", "shortcut_dp", "tangent_graph",
    "trap_length", "weighted_astar", "wrap_pi",
]
