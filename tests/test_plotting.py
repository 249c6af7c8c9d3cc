"""Figures: one colour per branch on a shared axes; plots only draw."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import hypoidlib as hl  # noqa: E402


def test_each_branch_on_an_axes_gets_its_own_colour():
    fig, ax = plt.subplots()
    colours = []
    for F in (0.1, 0.3, 1.0):
        br = hl.frequency_response(hl.Model(zeta=0.05, load=F, te=[0.05]), omega=(0.5, 1.5))
        n = len(ax.get_lines())
        br.plot(ax=ax, label=f"F = {F}")
        colours.append({line.get_color() for line in ax.get_lines()[n:]
                        if line.get_linestyle() in ("-", "--")})
    plt.close(fig)
    assert all(len(c) == 1 for c in colours)  # stable and unstable parts share the colour
    assert len(set.union(*colours)) == 3      # and the three loads differ
