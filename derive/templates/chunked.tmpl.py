{#- The chunked evaluation of every generated module: one copy for all templates (imported as a macro). -#}
{% macro chunked(allocate) -%}
def _chunked(kernel, shape, *args):
    """Evaluate ``kernel(out, *args)`` over the broadcast batch of ``args``, ``CHUNK`` sets at a time."""
    args = [np.asarray(a, dtype=float) for a in args]
    batch = np.broadcast_shapes(*(a.shape for a in args))
    n = int(np.prod(batch))
    out = np.{{ allocate }}((n,) + shape)
    flat = [a.reshape(()) if a.size == 1 else np.broadcast_to(a, batch).reshape(-1) for a in args]
    for s in range(0, n, CHUNK):
        e = min(s + CHUNK, n)
        kernel(out[s:e], *(a if a.ndim == 0 else a[s:e] for a in flat))
    return out.reshape(batch + shape)
{%- endmacro %}
