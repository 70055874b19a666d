"""A small SVG line/scatter chart for the bench scripts' documents (no plotting library on the
project's machines is needed: the charts are plain SVG text, readable in any browser).

    chart(series, title, xlabel, ylabel, logx=False, logy=False) -> SVG text or None
    series: [(label, colour, dashed, [(x, y), ...], markers)]   markers: 'line', 'dots', 'squares'
"""
import math

COLOURS = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2', '#7f7f7f', '#bcbd22',
           '#17becf']


def esc(s):
    return str(s).replace('&', '&amp;').replace('<', '&lt;').replace('>', '&gt;')


def fmt(v):
    if abs(v) >= 1e4:
        m, e = ('%.0e' % v).split('e')
        return '%se%d' % (m, int(e))
    return ('%g' % v).replace('e-0', 'e-').replace('e+0', 'e')


def _ticks_log(lo, hi):
    out = []
    for e in range(int(math.floor(lo)), int(math.ceil(hi)) + 1):
        for m in (1, 2, 5):
            v = m * 10 ** e
            if lo <= math.log10(v) <= hi:
                out.append(v)
    return out


def _ticks_lin(lo, hi):
    span = hi - lo
    step = 10 ** math.floor(math.log10(span / 5)) if span > 0 else 1
    for m in (1, 2, 5, 10):
        if span / (step * m) <= 8:
            step *= m
            break
    v = math.ceil(lo / step) * step
    out = []
    while v <= hi + 1e-12 * abs(hi):
        out.append(round(v, 12))
        v += step
    return out


def chart(series, title, xlabel, ylabel, logx=False, logy=False, hlines=()):
    """hlines: [(y, label)] drawn as thin grey reference lines (e.g. a goal)."""
    W, H, L, R, T, B = 760, 440, 70, 250, 36, 50
    ok = lambda p: (p[0] > 0 or not logx) and (p[1] > 0 or not logy)
    pts = [p for s in series for p in s[3] if ok(p)] + [(None, y) for y, _ in hlines]
    xs = [p[0] for p in pts if p[0] is not None]
    ys = [p[1] for p in pts]
    if not xs:
        return None
    tx = (lambda v: math.log10(v)) if logx else (lambda v: v)
    ty = (lambda v: math.log10(v)) if logy else (lambda v: v)
    x0, x1 = tx(min(xs)), tx(max(xs))
    y0, y1 = ty(min(ys)), ty(max(ys))
    if logx:  # half-decade bounds with a little room, so that no point sits on the frame
        x0, x1 = math.floor((x0 - 0.05) * 2) / 2, math.ceil((x1 + 0.05) * 2) / 2
    else:
        pad = 0.03 * (x1 - x0 or 1)
        x0, x1 = x0 - pad, x1 + pad
    if logy:
        y0, y1 = math.floor((y0 - 0.05) * 2) / 2, math.ceil((y1 + 0.05) * 2) / 2
    else:
        pad = 0.05 * (y1 - y0 or 1)
        y0, y1 = y0 - pad, y1 + pad

    def px(x):
        return L + (tx(x) - x0) / (x1 - x0) * (W - L - R)

    def py(y):
        return H - B - (ty(y) - y0) / (y1 - y0) * (H - T - B)

    o = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" viewBox="0 0 %d %d" '
         'font-family="sans-serif" font-size="12">' % (W, H, W, H),
         '<rect width="100%" height="100%" fill="white"/>',
         '<text x="%d" y="20" font-size="14" font-weight="bold">%s</text>' % (L, esc(title))]
    lo_x, hi_x = (10 ** x0, 10 ** x1) if logx else (x0, x1)
    lo_y, hi_y = (10 ** y0, 10 ** y1) if logy else (y0, y1)
    sparse = logx and x1 - x0 > 3  # many decades: label the powers of ten only
    for v in (_ticks_log(x0, x1) if logx else _ticks_lin(lo_x, hi_x)):
        X = px(v)
        o.append('<line x1="%.1f" y1="%d" x2="%.1f" y2="%d" stroke="#ddd"/>' % (X, T, X, H - B))
        if not sparse or abs(math.log10(v) - round(math.log10(v))) < 1e-9:
            o.append('<text x="%.1f" y="%d" text-anchor="middle">%s</text>' % (X, H - B + 16, fmt(v)))
    for v in (_ticks_log(y0, y1) if logy else _ticks_lin(lo_y, hi_y)):
        Y = py(v)
        o.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="#ddd"/>' % (L, Y, W - R, Y))
        o.append('<text x="%d" y="%.1f" text-anchor="end">%s</text>' % (L - 4, Y + 4, fmt(v)))
    for y, label in hlines:
        Y = py(y)
        o.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="#888" stroke-dasharray="2,3"/>' % (L, Y, W - R, Y))
        o.append('<text x="%d" y="%.1f" fill="#666" text-anchor="end">%s</text>' % (W - R - 4, Y - 4, esc(label)))
    o.append('<rect x="%d" y="%d" width="%d" height="%d" fill="none" stroke="black"/>' % (L, T, W - L - R, H - T - B))
    o.append('<text x="%d" y="%d" text-anchor="middle">%s</text>' % ((L + W - R) / 2, H - 12, esc(xlabel)))
    o.append('<text x="16" y="%d" text-anchor="middle" transform="rotate(-90 16 %d)">%s</text>'
             % ((T + H - B) / 2, (T + H - B) / 2, esc(ylabel)))
    for i, (label, colour, dashed, data, markers) in enumerate(series):
        data = sorted(p for p in data if ok(p))
        if not data:
            continue
        dash = ' stroke-dasharray="5,3"' if dashed else ''
        if markers == 'line' and len(data) > 1:
            o.append('<polyline fill="none" stroke="%s" stroke-width="1.6"%s points="%s"/>'
                     % (colour, dash, ' '.join('%.1f,%.1f' % (px(a), py(b)) for a, b in data)))
        for a, b in data:
            if markers == 'squares':
                o.append('<rect x="%.1f" y="%.1f" width="8" height="8" fill="%s"/>' % (px(a) - 4, py(b) - 4, colour))
            else:
                o.append('<circle cx="%.1f" cy="%.1f" r="%s" fill="%s"/>'
                         % (px(a), py(b), '3' if markers == 'line' else '2', colour))
        ly = T + 8 + 18 * i
        if markers == 'line':
            o.append('<line x1="%d" y1="%d" x2="%d" y2="%d" stroke="%s" stroke-width="2"%s/>'
                     % (W - R + 12, ly, W - R + 32, ly, colour, dash))
        else:
            o.append('<rect x="%d" y="%d" width="8" height="8" fill="%s"/>' % (W - R + 18, ly - 4, colour))
        o.append('<text x="%d" y="%d">%s</text>' % (W - R + 38, ly + 4, esc(label)))
    o.append('</svg>')
    return '\n'.join(o) + '\n'
