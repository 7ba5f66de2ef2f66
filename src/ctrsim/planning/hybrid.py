"""Hybrid A* for turn-limited agents (SPEC R25), compiled with numba.

A forward-only search over states (x, y, psi) on an agent's map, with the cell
semantics of R4 (white free, gray and black blocked; a start in a non-white cell first
escapes through non-black cells, as R4b). Each expansion flies the motion primitives:
arcs of length ``step`` with signed curvature in ``{-k_max, 0, +k_max}`` (or five:
``+-k_max / 2`` as well). A primitive is valid when every point sampled along it at
most a quarter cell apart lies in a free cell inside the grid; it ends early at the
first sample inside the goal ball B(p_g, D), where phase 2 takes over (R9).

One node is kept per (cell, heading bin): a node reaching a bin already closed is
dropped, one reaching an open bin with a smaller cost replaces the one there. Nodes are
expanded in the order (f, h, node number), node numbers in order of creation, so a
search is deterministic. The heuristic is the larger of the distance to the ball and
the grid cost-to-go (one Dijkstra from the goal cells per plan, on the non-black
cells, diagonal moves allowed past corners, in integer steps 5 and 7) scaled down to a
lower bound of a path's length: divided by the largest ratio of octile to Euclidean
distance and less one cell diagonal for the start's and the goal's offsets from their
cell centres.

Work arrays grow on demand: a search that runs out of node or bin room returns
``ROOM`` and the caller (HybridWorkspace.search) doubles them and searches again.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry import BLACK, WHITE
from .astar import heap_before as _before

ROOM = -1  # a search that ran out of node or bin room
STRAIGHT_COST, DIAGONAL_COST = 5, 7  # the cost-to-go's integer steps (7 / 5 < sqrt 2)
UNREACHED = np.iinfo(np.int64).max  # a cell the cost-to-go does not reach
SQRT2 = math.sqrt(2.0)
OCTILE_RATIO = math.sqrt(4.0 - 2.0 * SQRT2)  # the largest octile / Euclidean distance ratio
# columns of a plan row: pose (x, y, psi), then the arc flown from it: curvature, length
X, Y, PSI, CURVATURE, LENGTH = 0, 1, 2, 3, 4
# columns of conf, the search's scalars
(C_X0, C_Y0, C_RES, C_GX, C_GY, C_D, C_STEP, C_KMAX, C_HEADINGS, C_CURVES) = range(10)
_NODE_COLUMNS = 6  # x, y, psi, g, curvature, length
_SIZE, _NODES, _BLOCKS = 0, 1, 2  # the counts of a search: heap rows, nodes, cells' bins
_DI = np.array([1, -1, 0, 0, 1, 1, -1, -1], np.int64)
_DJ = np.array([0, 0, 1, -1, 1, -1, 1, -1], np.int64)


@njit(cache=True, no_cfunc_wrapper=True)
def arc_point(x, y, psi, k, s):
    """The pose (x, y, psi) after flying s (m) from (x, y, psi) on curvature k (1/m)."""
    if abs(k * s) < 1e-9:
        return x + s * math.cos(psi), y + s * math.sin(psi), psi
    a = psi + k * s
    return x + (math.sin(a) - math.sin(psi)) / k, y + (math.cos(psi) - math.cos(a)) / k, a


@njit(cache=True, no_cfunc_wrapper=True)
def _push(heap, size, f, h, node):
    """Insert (f, h, node) into the binary heap of size rows; return the new size."""
    k = size
    while k > 0:
        parent = (k - 1) >> 1
        if not _before(f, h, node, heap[parent, 0], heap[parent, 1], heap[parent, 2]):
            break
        heap[k, 0], heap[k, 1], heap[k, 2] = heap[parent, 0], heap[parent, 1], heap[parent, 2]
        k = parent
    heap[k, 0] = f
    heap[k, 1] = h
    heap[k, 2] = node
    return size + 1


@njit(cache=True, no_cfunc_wrapper=True)
def _pop(heap, size):
    """Remove the heap's first row (read it before); return the new size."""
    size -= 1
    lf, lh, ln = heap[size, 0], heap[size, 1], heap[size, 2]
    k = 0
    while True:
        c = 2 * k + 1
        if c >= size:
            break
        if c + 1 < size and _before(heap[c + 1, 0], heap[c + 1, 1], heap[c + 1, 2],
                                    heap[c, 0], heap[c, 1], heap[c, 2]):  # fmt: skip
            c += 1
        if not _before(heap[c, 0], heap[c, 1], heap[c, 2], lf, lh, ln):
            break
        heap[k, 0], heap[k, 1], heap[k, 2] = heap[c, 0], heap[c, 1], heap[c, 2]
        k = c
    heap[k, 0], heap[k, 1], heap[k, 2] = lf, lh, ln
    return size


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _link(c, b, links, head):
    """Put cell c first in bucket b (links (n, 2): each cell's previous and next)."""
    links[c, 0] = -1
    links[c, 1] = head[b]
    if head[b] >= 0:
        links[head[b], 0] = c
    head[b] = c


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _unlink(c, b, links, head):
    """Take cell c out of bucket b."""
    before, after = links[c, 0], links[c, 1]
    if before >= 0:
        links[before, 1] = after
    else:
        head[b] = after
    if after >= 0:
        links[after, 0] = before


@njit(cache=True, no_cfunc_wrapper=True)
def cost_to_go(colour, conf, dist, links):
    """Dijkstra from the goal cells (non-black cells that meet B(p_g, D)) over the
    non-black cells, 8-connected with diagonals allowed past corners, in integer steps
    of STRAIGHT_COST and DIAGONAL_COST (7 / 5 < sqrt 2: dist / STRAIGHT_COST is at most
    the octile cost, in cells): dist (nx * ny,) gets each cell's cost (UNREACHED where
    none). Dial's buckets, one per cost modulo DIAGONAL_COST + 1, as doubly linked lists
    in links (nx * ny, 2)."""
    nx, ny = colour.shape
    res, gx, gy, radius = conf[C_RES], conf[C_GX], conf[C_GY], conf[C_D]
    head = np.full(DIAGONAL_COST + 1, -1, np.int64)
    dist[:] = UNREACHED
    queued = 0
    for i in range(nx):
        for j in range(ny):
            lo_x = conf[C_X0] + i * res
            lo_y = conf[C_Y0] + j * res
            dx = max(lo_x - gx, 0.0, gx - lo_x - res)
            dy = max(lo_y - gy, 0.0, gy - lo_y - res)
            if colour[i, j] != BLACK and dx * dx + dy * dy <= radius * radius:
                dist[i * ny + j] = 0
                _link(i * ny + j, 0, links, head)
                queued += 1
    d = 0
    while queued > 0:
        while head[d % (DIAGONAL_COST + 1)] < 0:
            d += 1
        node = head[d % (DIAGONAL_COST + 1)]
        _unlink(node, d % (DIAGONAL_COST + 1), links, head)
        queued -= 1
        i, j = node // ny, node % ny
        for m in range(8):
            a, b = i + _DI[m], j + _DJ[m]
            if a < 0 or a >= nx or b < 0 or b >= ny or colour[a, b] == BLACK:
                continue
            nd = d + (STRAIGHT_COST if m < 4 else DIAGONAL_COST)
            c = a * ny + b
            if nd < dist[c]:
                if dist[c] == UNREACHED:
                    queued += 1
                else:
                    _unlink(c, dist[c] % (DIAGONAL_COST + 1), links, head)
                dist[c] = nd
                _link(c, nd % (DIAGONAL_COST + 1), links, head)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _heuristic(x, y, conf, dist, ny, i, j):
    """A lower bound (m) of the path length from (x, y) in cell (i, j) to the ball."""
    ball = max(0.0, math.hypot(x - conf[C_GX], y - conf[C_GY]) - conf[C_D])
    d = dist[i * ny + j]
    if d == UNREACHED:
        return np.inf
    grid = (d / STRAIGHT_COST - SQRT2) * conf[C_RES] / OCTILE_RATIO
    return max(ball, grid)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _cell(x, y, x0, y0, res, nx, ny):
    """The cell (i, j) of (x, y), or (-1, -1) outside the grid."""
    fi = (x - x0) / res
    fj = (y - y0) / res
    if not (0.0 <= fi < nx and 0.0 <= fj < ny):
        return -1, -1
    return int(fi), int(fj)


@njit(cache=True, no_cfunc_wrapper=True)
def fly_arc(colour, x0, y0, res, gx, gy, radius, x, y, psi, k, length, escaping, home,
            skip):  # fmt: skip
    """Fly length (m) on curvature k from (x, y, psi) over colour (origin x0, y0, cells
    of res m), escaping (through non-black cells, and the start's own cell home (linear
    index) whatever its colour, until the first white one) or not, sampled at most a
    quarter cell apart (SPEC R25), the samples within skip (m) of the start left out.
    Returns (valid, length flown (m), the end pose, escaping at its end, reached the
    ball B((gx, gy), radius); radius <= 0: none): the arc ends at its first sample in
    the ball."""
    nx, ny = colour.shape
    samples = max(1, math.ceil(length / (0.25 * res)))
    r2 = radius * radius
    ex, ey, epsi = x, y, psi
    for m in range(1, samples + 1):
        s = length * m / samples
        ex, ey, epsi = arc_point(x, y, psi, k, s)
        if s < skip:
            continue
        i, j = _cell(ex, ey, x0, y0, res, nx, ny)
        if i < 0:
            return False, s, ex, ey, epsi, escaping, False
        c = colour[i, j]
        if c == WHITE:
            escaping = False
        elif not escaping or (c == BLACK and i * ny + j != home):
            return False, s, ex, ey, epsi, escaping, False
        if radius > 0.0 and (ex - gx) ** 2 + (ey - gy) ** 2 <= r2 and not escaping:
            return True, s, ex, ey, epsi, escaping, True
    return True, length, ex, ey, epsi, escaping, False


@njit(cache=True, no_cfunc_wrapper=True)
def arcs_clear(colour, x0, y0, res, ci, cj, xy, arcs, leg, m, flown):
    """Are the arcs of a hybrid plan (xy (m, 2) their starts, arcs (m, 3) psi,
    curvature, length) still free on colour (SPEC R6 on-conflict) from flown (m) along
    arc leg, where the agent is, to the end? Non-black cells pass until the first white
    one when the agent's cell (ci, cj) is not white (R4b), and that cell whatever its
    colour."""
    escaping = colour[ci, cj] != WHITE
    home = ci * colour.shape[1] + cj
    for r in range(leg, m - 1):
        ok, _, _, _, _, escaping, _ = fly_arc(
            colour, x0, y0, res, 0.0, 0.0, 0.0, xy[r, 0], xy[r, 1], arcs[r, 0], arcs[r, 1],
            arcs[r, 2], escaping, home, flown if r == leg else 0.0)  # fmt: skip
        if not ok:
            return False
    return True


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _bin(psi, headings):
    """The heading bin of psi (rad) among headings bins."""
    b = math.floor((psi % (2.0 * math.pi)) / (2.0 * math.pi) * headings)
    return min(b, headings - 1)


@njit(cache=True, no_cfunc_wrapper=True)
def _open(node, k, colour, conf, dist, heap, nodes, parent, flags, cell_block, pool, counts,
          home):  # fmt: skip
    """Fly the primitive of curvature k from node and open the node it reaches, one per
    (cell, heading bin): a bin already closed, or open at no more cost, keeps its own.
    counts holds the heap's size, the nodes' and the bins' counts; home is the start's
    cell (linear), which an escape may leave whatever its colour (R4b). Returns False
    when the work room ran out."""
    nx, ny = colour.shape
    x0, y0, res = conf[C_X0], conf[C_Y0], conf[C_RES]
    ok, s, ex, ey, epsi, esc, goal = fly_arc(
        colour, x0, y0, res, conf[C_GX], conf[C_GY], conf[C_D], nodes[node, 0],
        nodes[node, 1], nodes[node, 2], k, conf[C_STEP], (flags[node] & 4) > 0, home,
        0.0)  # fmt: skip
    if not ok:
        return True
    i, j = _cell(ex, ey, x0, y0, res, nx, ny)
    cell = i * ny + j
    if cell_block[cell] < 0:
        if counts[_BLOCKS] == pool.shape[0]:
            return False
        cell_block[cell] = counts[_BLOCKS]
        pool[counts[_BLOCKS], :] = -1
        counts[_BLOCKS] += 1
    b = _bin(epsi, pool.shape[1])
    held = pool[cell_block[cell], b]
    ng = nodes[node, 3] + s
    if held >= 0 and not goal and (flags[held] & 1 or nodes[held, 3] <= ng):
        return True
    h = 0.0 if goal else _heuristic(ex, ey, conf, dist, ny, i, j)
    if h == np.inf:  # no way from that cell to the ball
        return True
    new = counts[_NODES]
    if new == nodes.shape[0] or counts[_SIZE] == heap.shape[0]:
        return False
    if held >= 0 and not goal:
        flags[held] |= 2
    counts[_NODES] += 1
    nodes[new, 0], nodes[new, 1], nodes[new, 2] = ex, ey, epsi
    nodes[new, 3], nodes[new, 4], nodes[new, 5] = ng, k, s
    parent[new] = node
    flags[new] = (4 if esc else 0) | (8 if goal else 0)
    if not goal:
        pool[cell_block[cell], b] = new
    counts[_SIZE] = _push(heap, counts[_SIZE], ng + h, h, new)
    return True


@njit(cache=True, no_cfunc_wrapper=True)
def search(colour, conf, start, dist, cell_links, heap, nodes, parent, flags, cell_block, pool,
           out):  # fmt: skip
    """Hybrid A* (SPEC R25) on colour from start (x, y, psi) to B(p_g, D); psi nan (an
    agent with no heading yet, which takes its first desired one, R16): any heading, the
    search starts from one per heading bin.

    conf holds the scalars (the C_ columns); dist, cell_links (cost_to_go's), heap,
    nodes (cap, 6), parent (cap,),
    flags (cap,) (bit 1: closed, 2: dropped, 4: escaping, 8: in the ball), cell_block
    (nx * ny,) and pool (blocks, headings) are work room. Writes the path into out as
    rows (x, y, psi, curvature, length) from the start and returns its row count; 0
    when there is no path, ROOM when the work room ran out.
    """
    nx, ny = colour.shape
    cost_to_go(colour, conf, dist, cell_links)
    si, sj = _cell(start[0], start[1], conf[C_X0], conf[C_Y0], conf[C_RES], nx, ny)
    if si < 0:
        return 0
    cell_block[:] = -1
    free = start[2] != start[2]  # no heading yet: a start node per heading bin
    seeds = pool.shape[1] if free else 1
    h0 = _heuristic(start[0], start[1], conf, dist, ny, si, sj)
    counts = np.zeros(3, np.int64)
    for b in range(seeds):
        nodes[b, 0], nodes[b, 1] = start[0], start[1]
        nodes[b, 2] = 2.0 * math.pi * b / seeds if free else start[2]
        nodes[b, 3], nodes[b, 4], nodes[b, 5] = 0.0, 0.0, 0.0
        parent[b] = -1
        flags[b] = 4 if colour[si, sj] != WHITE else 0
        counts[_SIZE] = _push(heap, counts[_SIZE], h0, h0, b)
    counts[_NODES] = seeds
    if math.hypot(start[0] - conf[C_GX], start[1] - conf[C_GY]) <= conf[C_D]:
        return _trace(0, nodes, parent, out)
    n_curves = int(conf[C_CURVES])
    while counts[_SIZE] > 0:
        node = np.int64(heap[0, 2])
        counts[_SIZE] = _pop(heap, counts[_SIZE])
        if flags[node] & 3:
            continue
        flags[node] |= 1
        if flags[node] & 8:
            return _trace(node, nodes, parent, out)
        for c in range(n_curves):
            k = conf[C_KMAX] * (2.0 * c / (n_curves - 1) - 1.0)
            if not _open(node, k, colour, conf, dist, heap, nodes, parent, flags, cell_block,
                         pool, counts, si * ny + sj):  # fmt: skip
                return ROOM
    return 0


@njit(cache=True, no_cfunc_wrapper=True)
def _trace(node, nodes, parent, out):
    """Write the path ending at node into out from its start; return its row count."""
    n = 0
    m = node
    while m >= 0:
        n += 1
        m = parent[m]
    r = n - 1
    m = node
    nk, ns = 0.0, 0.0  # the arc flown from a row: the next node's primitive
    while m >= 0:
        out[r, X], out[r, Y], out[r, PSI] = nodes[m, 0], nodes[m, 1], nodes[m, 2]
        out[r, CURVATURE], out[r, LENGTH] = nk, ns
        nk, ns = nodes[m, 4], nodes[m, 5]
        m = parent[m]
        r -= 1
    return n


class HybridWorkspace:
    """Work arrays of hybrid searches on one grid shape, grown when a search needs more."""

    def __init__(self, shape: tuple[int, int], headings: int) -> None:
        n = shape[0] * shape[1]
        self.shape = shape
        self.dist = np.zeros(n, np.int64)
        self.links = np.zeros((n, 2), np.int64)
        self.cell_block = np.zeros(n, np.int64)
        self.out = np.zeros((0, 5))
        self._room(1 << 14, max(1024, n // 16), headings, 1 << 14)

    def _room(self, n_nodes: int, n_blocks: int, headings: int, n_heap: int) -> None:
        """Work room for n_nodes nodes, n_blocks cells' heading bins and n_heap heap rows."""
        self.nodes = np.zeros((n_nodes, _NODE_COLUMNS))
        self.parent = np.zeros(n_nodes, np.int64)
        self.flags = np.zeros(n_nodes, np.int64)
        self.pool = np.zeros((n_blocks, headings), np.int64)
        self.heap = np.zeros((max(n_heap, n_nodes), 3))

    def search(self, colour: np.ndarray, conf: np.ndarray, start: np.ndarray) -> np.ndarray | None:
        """The hybrid A* path (rows x, y, psi, curvature, length; m, rad, 1/m) from start
        (x, y, psi) on colour with the scalars conf, or None when there is none."""
        while True:
            if self.out.shape[0] < self.nodes.shape[0]:
                self.out = np.zeros((self.nodes.shape[0], 5))
            n = search(colour, conf, start, self.dist, self.links, self.heap, self.nodes,
                       self.parent, self.flags, self.cell_block, self.pool,
                       self.out)  # fmt: skip
            if n != ROOM:
                return self.out[:n].copy() if n > 0 else None
            self._room(2 * self.nodes.shape[0], min(2 * self.pool.shape[0], self.dist.shape[0]),
                       self.pool.shape[1], 2 * self.heap.shape[0])  # fmt: skip
