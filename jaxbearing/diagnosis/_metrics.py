"""Agreement of a measured characteristic frequency with theory."""


def frequency_accuracy(measured_hz, theoretical_hz):
    r"""The thesis's accuracy (`method.md` section 3, erratum 8: with the absolute value):
    $100 - |C_d - T_d| / C_d \times 100$ in percent, $C_d$ the frequency found in an
    envelope spectrum, $T_d$ the theoretical one."""
    return 100.0 - abs(measured_hz - theoretical_hz) / measured_hz * 100.0
