"""One validation for every input: the Python API refuses what `deligrasp plan` and
`deligrasp grasp` refuse, with the same message."""

import pytest

import deligrasp

BAD_WIDTHS = [float("nan"), float("inf"), -1.0, 1e308]


@pytest.mark.parametrize("width_mm", BAD_WIDTHS)
def test_plan_refuses_the_widths_grasp_refuses(width_mm, tmp_path):
    with pytest.raises(ValueError) as planned:
        deligrasp.plan("raspberry", width_mm=width_mm)
    message = str(planned.value)
    assert "width_mm" in message and "[1, 105] mm" in message, message
    # Written as given, not as 309 digits.
    assert "0000000000" not in message
    with pytest.raises(ValueError) as grasped:
        deligrasp.grasp("raspberry", width_mm=width_mm, log=False)
    assert str(grasped.value) == message


def test_an_unknown_object_with_a_huge_width_is_refused_before_asking():
    # No server listens on port 9: a request would fail differently.
    with pytest.raises(ValueError) as e:
        deligrasp.plan("grand piano", width_mm=1e308, llm_base_url="http://127.0.0.1:9/v1")
    assert "width_mm" in str(e.value) and "LLM server" not in str(e.value)
