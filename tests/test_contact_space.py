"""The contact-space form of the Bloch matrix (runtime/mechanics/contact_space.py) against the direct
sparse product ``K(k) = B(k)^H D B(k)`` of ``BlochSystem.K`` (dispersion.py), which builds ``B(k)``
and ``D`` without dropping rows or taking square roots."""

import numpy as np
import pytest

from grainmech.runtime.assembly import hexagonal, paper_assembly
from grainmech.runtime.mechanics.contact_space import ContactSpace
from grainmech.runtime.mechanics.dispersion import bloch_system

KN, KS = 17.5, 8.75


@pytest.mark.parametrize("name", ["A", "B", "C", "hex1x2"])
@pytest.mark.parametrize("k_ns, G", [(0.0, 0.0), (0.0, 0.4), (3.0, 0.0), (3.0, 0.4)])
def test_contact_space_products_equal_the_bloch_matrix(name, k_ns, G):
    # hexagonal 1 x 2: one grain across the cell, so a grain touches its own image (both ends in one entry)
    asm = hexagonal(1, 2) if name == "hex1x2" else paper_assembly(name)
    bs = bloch_system(asm, k_n=KN, k_s=KS, k_ns=k_ns, G=G)
    cs = ContactSpace(bs)
    nc = bs.system.contacts.n_contacts
    # G = 0: the rotation row of every contact carries no energy and is dropped; K_ns = 0: D is diagonal
    assert cs.rows.size == (2 * nc if G == 0 else 3 * nc)
    assert (cs.D is None) == (k_ns == 0)
    rng = np.random.default_rng(7)
    for k in rng.uniform(-4.0, 4.0, (4, 2)):
        Bk, BkH = cs.matrices(k)
        np.testing.assert_array_equal(BkH.toarray(), Bk.toarray().conj().T)
        K = bs.K(k).toarray()
        Kc = BkH @ cs.apply_D(Bk.toarray())
        np.testing.assert_allclose(Kc, K, rtol=0, atol=1e-13 * np.abs(K).max())


def test_a_grain_touching_its_own_image_shares_one_entry():
    bs = bloch_system(hexagonal(1, 2), k_n=KN, k_s=0.0)
    cs = ContactSpace(bs)
    Bk, _ = cs.matrices(np.array([0.7, 0.0]))
    # the contact of grain 0 with its image across x: its normal row is n.(u_b e^{i k.l} - u_a), one entry
    # per DOF with the value (e^{i k l} - 1) sqrt(k_n) n_1 (n = e_1, l = (1, 0) mm)
    c = bs.system.contacts
    self_contacts = np.flatnonzero(c.a == c.b)
    assert self_contacts.size > 0
    row = np.flatnonzero(cs.contact == self_contacts[0])[0]
    vals = Bk.toarray()[row]
    n, l = c.normal[self_contacts[0]], c.l[self_contacts[0]]
    expect = np.sqrt(KN) * (np.exp(1j * 0.7 * l[0]) - 1.0) * n
    g = c.a[self_contacts[0]]
    cols = [np.flatnonzero(bs.system.dofs == 3 * g + j)[0] for j in (0, 1)]    # DOF 3 g + {0, 1, 2}
    np.testing.assert_allclose(vals[cols], expect, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("k_ns, G", [(0.0, 0.0), (3.0, 0.4)])
def test_contacts_listed_with_a_after_b_give_the_same_bloch_matrix(k_ns, G):
    # each contact of assembly B written the other way round (a <-> b, shift and l negated): the same
    # contacts, but the last key of the merged B_a / B_b pattern now belongs to B_a alone (the last row's
    # largest DOF is grain a's), which the pattern's scatter of B_b must still cover (its minlength)
    from dataclasses import replace

    asm = paper_assembly("B")
    c = bloch_system(asm, k_n=KN, k_s=KS).system.contacts
    swapped = replace(c, a=c.b.copy(), b=c.a.copy(), shift=-c.shift, l=-c.l)
    assert swapped.a[-1] > swapped.b[-1]
    bs = bloch_system(asm, k_n=KN, k_s=KS, k_ns=k_ns, G=G, contacts=swapped)
    cs = ContactSpace(bs)
    ref = bloch_system(asm, k_n=KN, k_s=KS, k_ns=k_ns, G=G)   # the contacts as find_contacts lists them
    for k in np.random.default_rng(3).uniform(-4.0, 4.0, (3, 2)):
        Bk, BkH = cs.matrices(k)
        Kc = BkH @ cs.apply_D(Bk.toarray())
        K = ref.K(k).toarray()
        np.testing.assert_allclose(Kc, K, rtol=0, atol=1e-13 * np.abs(K).max())
        np.testing.assert_allclose(bs.K(k).toarray(), K, rtol=0, atol=1e-13 * np.abs(K).max())
