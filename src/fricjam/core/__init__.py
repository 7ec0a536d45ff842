"""The model: the periodic box, the grains, the Hertz-Mindlin contact law with its force kernel,
the contact network and the :class:`~fricjam.core.packing.Packing` value with its file.

Nothing here moves grains: a packing is made in :mod:`fricjam.dem` and analysed in
:mod:`fricjam.analysis`, both of which read the contact law from here and only from here.
"""
