"""Figures: waveforms, envelopes and envelope spectra with the fault families marked.

May import from every stage before it (matplotlib is imported lazily)."""
from ._figures import (
    default_band as default_band,
    draw_ses_panel as draw_ses_panel,
    p_text as p_text,
    plot_diagnosis as plot_diagnosis,
    plot_order_diagnosis as plot_order_diagnosis,
    plot_waveform_and_envelope as plot_waveform_and_envelope,
)
