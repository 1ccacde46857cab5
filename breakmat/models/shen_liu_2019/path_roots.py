r"""The root tables of a breakage path (:class:`PathRoots`): the yield's roots along the path,
for the return mapping's walk (:mod:`.yield_roots`, module docstring)."""

from __future__ import annotations

import numpy as np

from .breakage import BreakagePath
from .yield_roots import (
    _Bracket,
    bracketed_root,
    clip_to_path,
    cubic_gathered,
    gather,
    no_shear,
    phi_piece,
)


class PathRoots:
    """The first downward crossing of the yield along one breakage path (module docstring).

    Building it tabulates, once per path, ln Q at the nodes (-inf where Q <= 0), 1/eta and the
    sparse table of range minima of Q: level j holds min(Q[p : p + 2^j]) at p <= N - 2^j and
    -inf beyond (a block that runs past the table end is never skipped); every level has one
    more entry, -inf, at p = N. It also holds a uniform grid over [t_0, t_end] (cells about
    the shortest interval, at most 8 N of them) with the interval at each cell edge, for
    :meth:`locate`.
    """

    def __init__(self, path: BreakagePath):
        self.path = path
        Q = path.Q
        N = Q.size
        levels = [np.append(Q, -np.inf)]
        h = 1
        while 2 * h <= N:
            prev = levels[-1]
            nxt = np.full(N + 1, -np.inf)
            nxt[: N + 1 - 2 * h] = np.minimum(prev[: N + 1 - 2 * h], prev[h : N + 1 - h])
            levels.append(nxt)
            h *= 2
        with np.errstate(divide="ignore", invalid="ignore"):
            lnQ = np.where(Q > 0, np.log(np.where(Q > 0, Q, 1.0)), -np.inf)
        self.levels = levels
        self.lnQ = lnQ
        self.inv_eta = 1.0 / path.eta
        t = path.t
        span = t[-1] - t[0]
        if span > 0:
            h_min = np.diff(t).min()
            cells = int(min(np.ceil(span / h_min), 8 * N)) if h_min > 0 else 8 * N
            self._cell_scale = cells / span
            edges = t[0] + np.arange(cells + 1) / self._cell_scale
        else:  # a path of no length: one cell
            self._cell_scale = 0.0
            edges = t[:1]
        self._cell_interval = path.locate(edges)

    def locate(self, tc):
        """``path.locate(tc)`` (the interval [t_i, t_i+1] holding tc, clipped to the table) for
        path coordinates ``tc`` clipped to the path, without a binary search per point: the
        interval at the edge of the grid cell before tc's, then forward node by node (a few
        steps at most); a point whose start is not at or before tc (rounding at a cell edge,
        or nan) is located by ``path.locate``."""
        path = self.path
        tn = path.t
        last = tn.size - 2
        cells = self._cell_interval.size - 1
        with np.errstate(invalid="ignore"):  # nan: any cell (located afresh below)
            c = ((tc - tn[0]) * self._cell_scale).astype(np.intp)
        np.clip(c - 1, 0, cells, out=c)
        i = self._cell_interval.take(c)
        ok = tn.take(i) <= tc
        if not ok.all():
            bad = np.flatnonzero(~ok)
            i[bad] = path.locate(tc[bad])
        idx = np.flatnonzero((tn.take(i + 1) <= tc) & (i < last))
        while idx.size:
            i[idx] += 1
            j = i[idx]
            idx = idx[(tn.take(j + 1) <= tc[idx]) & (j < last)]
        return i

    def first_below(self, first, q_star):
        """Per point, the first node index k >= first with Q_k <= q_star (N if none).

        Exponential search over the sparse table of range minima: blocks of 1, 2, 4, ... nodes
        are skipped while their minimum is above q_star, and the first block that is not is
        halved down to the node. A point that crosses d nodes costs O(log d) (at most
        O(log N)); the answer is that of a plain binary lifting from the top level.
        """
        levels = self.levels
        top = len(levels) - 1
        N = self.path.Q.size
        p = np.minimum(first, N).astype(int)
        q = np.asarray(q_star, dtype=float)
        out = p.copy()
        rows = None  # the points still skipping, indices into out (None: all of them)
        j = 0
        while True:
            lev = min(j, top)
            skip = levels[lev].take(p) > q
            hit = np.flatnonzero(~skip)
            if hit.size:  # the node is in [p, p + 2^lev): halve the block down
                every = hit.size == p.size
                ph, qh = (p, q) if every else (p[hit], q[hit])
                for i in range(lev - 1, -1, -1):
                    ph = ph + (levels[i].take(ph) > qh) * (2**i)
                out[hit if rows is None else rows[hit]] = ph
                if every:
                    break
                keep = np.flatnonzero(skip)
                rows = keep if rows is None else rows[keep]
                p, q = p[keep], q[keep]
            p = p + 2**lev
            j += 1
        hit = levels[0].take(out) <= q_star  # levels[0][N] = -inf
        return out if hit.all() else np.where(hit, out, N)

    def walk(
        self,
        t0,
        eta0,
        Zv_n,
        dh,
        c0,
        phi0,
        start0=None,
        shear=None,
        gterm=no_shear,
        *,
        root_tol,
        yield_tol,
        max_iter,
    ):
        """Find, per point, the first t > t0 on the path where phi crosses down through 0.

        Per point, (m,): with w(t) = (1/eta0 + 1/eta(t))/2, Z_v = Zv_n + dh w and
        |dev Z|^2 = a0 + 2 a1 w + a2 w^2 (``shear`` = (a0, a1, a2); None: no shear),
        phi(t) = ln Q(t) + (5/2) ln Z_v + G(|dev Z|^2 / Z_v^2) - c0 (``gterm`` gives G and
        dG/d(rho^2)), and phi(t0) = phi0 > 0. ``start0`` is the interval holding t0
        (``path.locate(t0)``). ``root_tol`` (relative, on t), ``yield_tol`` (on phi) and
        ``max_iter`` control :func:`bracketed_root`. Returns a dict with ``t``, ``saturated``,
        ``converged``, ``phi``, the ``interval`` holding t and eta, eta_t, Q, Q_t at t.
        """
        path = self.path
        w0 = 1.0 / eta0
        if shear is None:
            z = np.zeros_like(Zv_n)
            shear = (z, z, z)
        a0, a1, a2 = shear
        if start0 is None:
            start0 = path.locate(t0)  # interval holding t0
        args = (w0, Zv_n, dh, c0, a0, a1, a2)
        start = self._skip_ahead(start0, args, gterm)
        br = self._scan(t0, phi0, start0, start, args, gterm)
        saturated, interval, lo_t, lo_phi = br.saturated, br.interval, br.lo_t, br.lo_phi
        # the Hermite pieces holding the roots, gathered once per point
        ti = path.t.take(interval)
        cub = path.cubics
        ce = gather(cub["eta"], interval)
        cq = gather(cub["Q"], interval)
        # phi at lo where it came from a later node boundary: recompute (nan marks it)
        need = np.flatnonzero(np.isnan(lo_phi) & ~saturated)
        if need.size:
            lo_phi[need] = phi_piece(
                clip_to_path(path, lo_t[need]) - ti[need],
                [c[need] for c in ce],
                [c[need] for c in cq],
                [v[need] for v in args],
                gterm,
            )[0]
        t, phi, conv = bracketed_root(
            path,
            lo_t,
            br.hi_t,
            lo_phi,
            br.hi_phi,
            ti,
            ce,
            cq,
            args,
            saturated,
            gterm=gterm,
            root_tol=root_tol,
            yield_tol=yield_tol,
            max_iter=max_iter,
        )
        u = clip_to_path(path, t) - ti
        eta, eta_t = cubic_gathered(ce, u)
        Q, Q_t = cubic_gathered(cq, u)
        return {
            "t": t,
            "saturated": saturated,
            "converged": conv,
            "phi": phi,
            "interval": interval,
            "eta": eta,
            "eta_t": eta_t,
            "Q": Q,
            "Q_t": Q_t,
        }

    def _skip_ahead(self, start0, args, gterm):
        """The last node that the scan can skip, per point (``start0`` where none can be).

        With dh >= 0 and eta falling along the path, w rises from w0 to at most
        w1 = (w0 + max 1/eta)/2, so Z_v(t) >= Zv_n + dh w0 and rho <= rho_ub =
        (sqrt(a0) + w1 sqrt(a2)) / (Zv_n + dh w0); G is concave in rho^2 (driver "p") or
        increasing ("energy"), so G >= G_lb = min(G(0), G(rho_ub^2)). No node before the first
        one where Q_k (Zv_n + dh w0)^(5/2) exp(G_lb) <= exp(c0) can cross; beyond node k,
        1/eta >= 1/eta_k, which tightens the Z_v bound twice (the scan's windows then mostly hit
        at once).
        """
        w0, Zv_n, dh, c0, a0, _, a2 = args
        N = self.path.t.size
        start = start0.copy()  # last node scanned so far (next window begins at start + 1)
        ahead = dh >= 0
        every = bool(ahead.all())
        if every or np.any(ahead):
            sub = slice(None) if every else ahead
            zs, hs, cs, ws = Zv_n[sub], 0.5 * dh[sub], c0[sub], w0[sub]
            inv_eta = self.inv_eta
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                zlb = zs + 2.0 * hs * ws
                w1 = 0.5 * (ws + inv_eta.max())
                r_ub = (np.sqrt(a0[sub]) + w1 * np.sqrt(a2[sub])) / zlb
                r2_ub = np.where(zlb > 0, r_ub * r_ub, np.inf)
                g0 = gterm(np.zeros(1), derivative=False)[0]
                g_lb = np.minimum(g0, gterm(r2_ub, derivative=False)[0])
                cg = cs - g_lb
                q_star = np.exp(cg - 2.5 * np.log(zlb))
            # nan (no bound, e.g. Z_v <= 0) -> inf: no node is skipped
            k_f = self.first_below(start0[sub] + 1, np.fmin(q_star, np.inf))
            for _ in range(2):
                kk = np.minimum(k_f, N - 1)
                with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                    q2 = np.exp(cg - 2.5 * np.log(zs + hs * (ws + inv_eta.take(kk))))
                k_f = np.maximum(k_f, self.first_below(k_f, np.fmin(q2, np.inf)))
            start[sub] = np.maximum(start0[sub], k_f - 1)
        return start

    def _scan(self, t0, phi0, start0, start, args, gterm) -> _Bracket:
        """Scan the nodes from ``start`` + 1 in windows of 2, 4, 8, ... nodes, on the points still
        walking, to the first node where phi <= 0, which brackets the crossing."""
        N = self.path.t.size
        br = _Bracket(self.path, t0, phi0)
        rows = np.arange(t0.size)
        nxt = start + 1
        cols = list(args)  # (w0, Zv_n, dh, c0, a0, a1, a2) of the points still walking
        prev_ph = np.full(t0.size, np.nan)  # phi at the node before the window (nan: not scanned)
        width = 2
        while rows.size:
            kc, ph = self._window(nxt[:, None] + np.arange(width), cols, gterm)
            hit = ph <= 0
            if width == 2:  # the first window: two columns, no reductions over axis 1
                h0 = hit[:, 0]
                found = h0 | hit[:, 1]
            else:
                found = hit.any(axis=1)
            fr = np.flatnonzero(found)
            if fr.size:
                j = (~h0[fr]).astype(int) if width == 2 else np.argmax(hit[fr], axis=1)
                pp = np.where(j > 0, ph[fr, np.maximum(j - 1, 0)], prev_ph[fr])
                br.crossing(rows[fr], kc[fr, j], ph[fr, j], pp, start0, t0, phi0)
                if fr.size == rows.size:
                    break
            rest = np.flatnonzero(~found)
            prev_ph = ph[rest, -1]
            rows = rows[rest]
            cols = [v[rest] for v in cols]
            nxt = nxt[rest] + width
            ended = nxt > N - 1  # every node scanned, no crossing
            if np.any(ended):
                br.path_end(rows[ended], t0)
                keep = ~ended
                rows, nxt, prev_ph = rows[keep], nxt[keep], prev_ph[keep]
                cols = [v[keep] for v in cols]
            width *= 2
        return br

    def _window(self, k, cols, gterm):
        """phi at the nodes k, (rows, width), of a window: -inf where Q <= 0, Z_v <= 0 or
        G = -inf, +inf beyond the table end (the node indices returned are clipped to it)."""
        w0, Zv_n, dh, c0, a0, a1, a2 = (v[:, None] for v in cols)
        N = self.path.t.size
        valid = k <= N - 1
        every = bool(valid.all())
        kc = k if every else np.minimum(k, N - 1)
        # in place: w = (w0 + 1/eta_k)/2, Z_v = Zv_n + dh w, rho^2 = (a0 + w (2 a1 + a2 w))/Z_v^2,
        # phi = ln Q_k + (5/2) ln Z_v + G - c0
        w = self.inv_eta.take(kc)
        w += w0
        w *= 0.5
        with np.errstate(divide="ignore", invalid="ignore"):
            Zv = dh * w
            Zv += Zv_n
            r2 = a2 * w
            r2 += 2.0 * a1
            r2 *= w
            r2 += a0
            r2 /= Zv * Zv
            G = gterm(r2, derivative=False)[0]
            ph = np.log(Zv)
            ph *= 2.5
            ph += self.lnQ.take(kc)
            ph += G
            ph -= c0
        bad = ~(Zv > 0) | ~(G > -np.inf)
        if bad.any():
            ph[bad] = -np.inf
        if not every:
            ph[~valid] = np.inf
        return kc, ph


__all__ = ["PathRoots"]
