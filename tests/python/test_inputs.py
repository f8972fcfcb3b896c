"""One validation for every input: the Python API refuses what `deligrasp plan` and
`deligrasp grasp` refuse, with the same message; its exceptions show no raw control
character and no API key, however the server echoes it."""

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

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


HOSTILE = "\x1b[31mred\x1b[0m \x7f \x9b2J"


@pytest.mark.parametrize(
    "call",
    [
        lambda: deligrasp.read_log(HOSTILE),
        lambda: deligrasp.plan("raspberry", config=HOSTILE),
        lambda: deligrasp.grasp("raspberry", config=HOSTILE, log=False),
    ],
)
def test_exception_messages_carry_no_raw_control_characters(call):
    with pytest.raises((ValueError, OSError)) as e:
        call()
    message = str(e.value)
    raw = [c for c in message if (ord(c) < 0x20 and c not in "\n\t") or 0x7F <= ord(c) <= 0x9F]
    assert not raw, repr(message)
    assert "\\u{1b}[31mred" in message, repr(message)


KEY = 'sk-Py7/Wz"Kp9Lm3xR8vB2nY5'


def _echoing_server(body):
    """A server on 127.0.0.1 answering every POST with HTTP 401 and ``body``."""

    class Echo(BaseHTTPRequestHandler):
        def do_POST(self):
            self.rfile.read(int(self.headers.get("Content-Length", 0)))
            data = body.encode()
            self.send_response(401)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def log_message(self, *args):
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Echo)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


@pytest.mark.parametrize(
    "echo",
    [
        json.dumps(KEY)[1:-1],
        json.dumps(KEY)[1:-1].replace("/", "\\/"),
        "".join(f"\\u{ord(c):04x}" for c in KEY),
    ],
)
def test_a_key_the_server_echoes_is_not_in_the_exception(echo, monkeypatch, tmp_path):
    server = _echoing_server('{"error": {"message": "Incorrect API key provided: %s"}}' % echo)
    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    try:
        with pytest.raises(ValueError) as e:
            deligrasp.plan(
                "a ceramic figurine",
                width_mm=50,
                llm_base_url=f"http://127.0.0.1:{server.server_address[1]}/v1",
                no_cache=True,
            )
    finally:
        server.shutdown()
    message = str(e.value)
    assert "401" in message and "<redacted>" in message, message
    fragments = [KEY[i : i + 8] for i in range(len(KEY) - 7)]
    assert not [f for f in fragments if f in message], message


MUG_ANSWER = json.dumps({
    "grasp_description": "pick a ceramic mug", "complete_grasp": True, "weight": "medium",
    "mass_g": 350, "compliance": "low", "k_n_per_m": 5000, "friction_coefficient": 0.5,
    "goal_aperture_mm": 78, "dx_mm": 1, "df_n": 0.5, "force_deviation": None,
})


def _recording_server(models):
    """A local server on 127.0.0.1 listing ``models`` and answering every chat request
    with a valid JSON plan; ``server.bodies`` holds the chat requests it was sent."""
    bodies = []

    class Local(BaseHTTPRequestHandler):
        def _send(self, doc):
            data = json.dumps(doc).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def do_GET(self):
            self._send({"object": "list", "data": [
                {"id": m, "object": "model", "owned_by": "me", "created": 0} for m in models
            ]})

        def do_POST(self):
            bodies.append(json.loads(self.rfile.read(int(self.headers["Content-Length"]))))
            self._send({"id": "x", "object": "chat.completion", "choices": [{
                "index": 0, "finish_reason": "stop",
                "message": {"role": "assistant", "content": MUG_ANSWER},
            }]})

        def log_message(self, *args):
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Local)
    server.bodies = bodies
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def test_plan_takes_the_cli_llm_flags_as_keywords(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("MY_LAB_KEY", "sk-lab-key-0123456789")
    server = _recording_server(["smollm2"])
    url = f"http://127.0.0.1:{server.server_address[1]}/v1"
    try:
        p = deligrasp.plan(
            "ceramic mug", width_mm=80, llm_base_url=url, model="smollm2", format="json",
            no_cache=True, api_key_env="MY_LAB_KEY", temperature=0.1,
            json_mode="json_object", max_tokens=300, llm_timeout_s=5,
        )
        with pytest.raises(ValueError, match="no-such-model") as unknown:
            deligrasp.plan("ceramic mug", width_mm=80, llm_base_url=url,
                           model="no-such-model", no_cache=True)
    finally:
        server.shutdown()
    assert p.mass_g == 350.0 and p.structured_output["json_mode"] == "json_object"
    (body,) = server.bodies
    assert body["model"] == "smollm2"
    assert body["max_tokens"] == 300 and body["temperature"] == 0.1
    assert body["response_format"]["type"] == "json_object"
    assert "smollm2" in str(unknown.value), "names the models the server has"


@pytest.mark.parametrize(
    "keywords, field",
    [
        ({"json_mode": "yaml"}, "json_mode"),
        ({"max_tokens": -1}, "max_tokens"),
        ({"temperature": 3.0}, "temperature"),
        ({"llm_timeout_s": 0.0}, "timeout_s"),
    ],
)
def test_bad_llm_keywords_are_value_errors_naming_them(keywords, field):
    with pytest.raises(ValueError, match=field):
        deligrasp.plan("raspberry", **keywords)
