"""The viewer's record of its meshcat scene, the standalone HTML page, and the window.

:class:`SceneRecord` keeps every command sent, per path, so a page opened later,
or a file written with no server at all, gets the whole scene; its
:meth:`SceneRecord.static_html` inlines meshcat's page script, the scene and the
animation in one file. :class:`Window` is what ``meshcat.Visualizer`` writes
to: every command goes to the record and, with a server, to the server.
"""

from __future__ import annotations

import base64
import contextlib
import html
import json
import warnings
import webbrowser
from dataclasses import dataclass, field
from pathlib import Path

import umsgpack

from gripwalk.viz.meshes import ReplayMesh
from gripwalk.viz.server import ServerProcess, ViewerError

with warnings.catch_warnings():
    # meshcat 0.3.2 imports zmq.eventloop.ioloop, deprecated since pyzmq 17
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat

__all__ = ["REPLY_TIMEOUT", "SceneRecord"]

#: Seconds to wait for the server to answer one command.
REPLY_TIMEOUT = 30.0

_VIEWER_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"


@dataclass
class _Node:
    object: bytes | None = None
    transform: bytes | None = None
    properties: dict[str, bytes] = field(default_factory=dict)
    #: on the standalone page, the object as a shared mesh: (mesh, set_object command
    #: whose geometry the page fills in from the mesh)
    shared: tuple[ReplayMesh, dict] | None = None


class SceneRecord:
    """The viewer's own copy of the meshcat scene, command by command.

    It keeps, per path, the latest object, transform and value of each property,
    and the latest animation: what a page that opens the scene needs.
    """

    def __init__(self) -> None:
        self._nodes: dict[tuple[str, ...], _Node] = {}
        self.animation: bytes | None = None
        self.commands_sent = 0

    def apply(self, lowered: dict, packed: bytes) -> None:
        """Record one lowered meshcat command (``packed`` is its msgpack bytes)."""
        self.commands_sent += 1
        kind = lowered["type"]
        if kind == "set_animation":
            self.animation = packed
            return
        path = tuple(p for p in lowered.get("path", "").split("/") if p)
        if kind == "delete":
            for key in [k for k in self._nodes if k[: len(path)] == path]:
                del self._nodes[key]
            return
        node = self._nodes.setdefault(path, _Node())
        if kind == "set_object":
            node.object = packed
            node.shared = None
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties[lowered["property"]] = packed

    @property
    def object_paths(self) -> list[str]:
        """Paths that hold an object (``/meshcat/terrain``, ...), in the order they were set."""
        return ["/" + "/".join(k) for k, node in self._nodes.items() if node.object is not None]

    @property
    def paths(self) -> list[str]:
        """Every path the scene has touched."""
        return ["/" + "/".join(k) for k in self._nodes]

    def has(self, prefix: str) -> bool:
        """Whether an object lies at ``prefix`` or below it."""
        prefix = prefix.rstrip("/")
        return any(p == prefix or p.startswith(prefix + "/") for p in self.object_paths)

    def share_mesh(self, path: str, mesh: ReplayMesh, command: dict) -> None:
        """Draw the object at ``path`` on the standalone page as ``command``, a
        ``set_object`` whose geometry (``object.object.geometry``, its uuid) the page
        makes from ``mesh``: the page embeds each mesh once, however many objects
        show it. The live server keeps the object as it was sent.

        Raises:
            KeyError: no object at ``path``.
        """
        key = tuple(p for p in path.split("/") if p)
        node = self._nodes[key]
        if node.object is None:
            raise KeyError(path)
        node.shared = (mesh, command)

    @property
    def shared_paths(self) -> list[str]:
        """The paths whose objects the standalone page draws from shared meshes."""
        return ["/" + "/".join(k) for k, node in self._nodes.items() if node.shared is not None]

    def page(self) -> tuple[list[ReplayMesh], list[str | dict]]:
        """What the standalone page embeds: the shared meshes, each once, and the
        scene's commands in the order of :meth:`commands`, each the base64 of its
        msgpack bytes or, for an object of a shared mesh, ``{"mesh": i, "command":
        set_object}`` (``i`` indexes the meshes)."""
        meshes: list[ReplayMesh] = []
        index: dict[int, int] = {}
        items: list[str | dict] = []
        for packed, node in self._ordered():
            if node is not None and node.shared is not None:
                mesh, command = node.shared
                if id(mesh) not in index:
                    index[id(mesh)] = len(meshes)
                    meshes.append(mesh)
                items.append({"mesh": index[id(mesh)], "command": command})
            else:
                items.append(base64.b64encode(packed).decode("ascii"))
        return meshes, items

    def _ordered(self) -> list[tuple[bytes, _Node | None]]:
        """The commands of :meth:`commands`, each with its node if it sets an object."""
        keys = sorted(self._nodes, key=len)  # stable: parents before children
        out: list[tuple[bytes, _Node | None]] = [
            (self._nodes[k].object, self._nodes[k]) for k in keys if self._nodes[k].object
        ]
        for k in keys:
            out.extend((p, None) for p in self._nodes[k].properties.values())
        out.extend(
            (self._nodes[k].transform, None) for k in keys if self._nodes[k].transform is not None
        )
        if self.animation is not None:
            out.append((self.animation, None))
        return out

    def commands(self) -> list[bytes]:
        """The scene as msgpack commands: objects (parents first), properties,
        transforms, then the animation."""
        return [packed for packed, _ in self._ordered()]

    def static_html(self, title: str = "gripwalk", legend: str = "") -> str:
        """One standalone HTML file: meshcat's page script, the scene and the animation
        (each shared mesh once, :meth:`page`)."""
        js = _VIEWER_JS.read_text(encoding="utf-8")
        meshes, items = self.page()
        payload = json.dumps(items, separators=(",", ":"))
        mesh_payload = json.dumps([m.payload() for m in meshes], separators=(",", ":"))
        legend_html = (
            f'<div id="gripwalk-legend">{html.escape(legend).replace(chr(10), "<br>")}</div>'
            if legend
            else ""
        )
        return _HTML_TEMPLATE.format(
            title=html.escape(title),
            js=js,
            commands=payload,
            meshes=mesh_payload,
            legend=legend_html,
        )


_HTML_TEMPLATE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#gripwalk-legend {{ position: absolute; left: 8px; bottom: 8px; padding: 4px 8px;
  font: 12px sans-serif; color: #222; background: rgba(255, 255, 255, 0.75); }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{legend}
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
// each mesh once (base64 of little-endian arrays); the objects that show it name it
var gripwalkMeshes = {meshes};
var gripwalkCommands = {commands};
function gripwalkBytes(text) {{
  var raw = atob(text);
  var bytes = new Uint8Array(raw.length);
  for (var i = 0; i < raw.length; i++) {{ bytes[i] = raw.charCodeAt(i); }}
  return bytes;
}}
var gripwalkArrays = [];
function gripwalkGeometry(i, uuid) {{
  var mesh = gripwalkMeshes[i];
  if (!gripwalkArrays[i]) {{
    gripwalkArrays[i] = {{
      position: new Float32Array(gripwalkBytes(mesh.position).buffer),
      index: new window[mesh.indexType](gripwalkBytes(mesh.index).buffer),
      normal: mesh.normal ? new Int8Array(gripwalkBytes(mesh.normal).buffer) : null,
      color: mesh.color ? new Uint8Array(gripwalkBytes(mesh.color).buffer) : null
    }};
  }}
  var a = gripwalkArrays[i];
  var attributes = {{
    position: {{itemSize: 3, type: "Float32Array", array: a.position, normalized: false}}
  }};
  if (a.normal) {{
    attributes.normal = {{itemSize: 3, type: "Int8Array", array: a.normal, normalized: true}};
  }}
  if (a.color) {{
    attributes.color = {{itemSize: 3, type: "Uint8Array", array: a.color, normalized: true}};
  }}
  return {{uuid: uuid, type: "BufferGeometry",
          data: {{attributes: attributes, index: {{type: mesh.indexType, array: a.index}}}}}};
}}
gripwalkCommands.forEach(function (item) {{
  if (typeof item === "string") {{
    viewer.handle_command_bytearray(gripwalkBytes(item));
    return;
  }}
  var command = item.command;
  command.object.geometries = [gripwalkGeometry(item.mesh, command.object.object.geometry)];
  viewer.handle_command(command);
}});
// "page.html#t=1.5": show the animation paused at t = 1.5 s of simulated time
var gripwalkSeek = /[#&]t=([0-9.eE+-]+)/.exec(window.location.hash);
if (gripwalkSeek && viewer.animator.actions.length > 0) {{
  viewer.animator.pause();
  viewer.animator.seek(parseFloat(gripwalkSeek[1]));
}}
</script>
</body>
</html>
"""


class Window:
    """What ``meshcat.Visualizer`` needs of a window: every command goes to the
    record and, when there is a server, to the server.

    meshcat's own window waits for the server's reply after every command (a
    ZeroMQ REQ socket). This one talks to the same REP socket through a DEALER
    socket, so the commands of a frame go out back to back and their replies are
    collected once, by :meth:`flush`.
    """

    #: Commands in flight before the window waits for their replies.
    MAX_IN_FLIGHT = 256

    def __init__(self, record: SceneRecord, server: ServerProcess | None) -> None:
        self.record = record
        self.server = server
        self.web_url = server.web_url if server is not None else None
        self.zmq_socket = None
        self._in_flight = 0
        if server is not None:
            import zmq

            self.zmq_socket = zmq.Context.instance().socket(zmq.DEALER)
            self.zmq_socket.setsockopt(zmq.LINGER, 0)
            self.zmq_socket.connect(server.zmq_url)

    def _reply(self, timeout: float | None) -> bytes:
        if timeout is not None and not self.zmq_socket.poll(int(timeout * 1000)):
            raise ViewerError(f"the meshcat server at {self.server.zmq_url} did not answer")
        frames = self.zmq_socket.recv_multipart()
        return frames[-1]

    def flush(self, timeout: float = REPLY_TIMEOUT) -> None:
        """Wait for the replies to every command sent."""
        while self._in_flight:
            reply = self._reply(timeout)
            self._in_flight -= 1
            if reply != b"ok":
                raise ViewerError(f"the meshcat server refused a command: {reply[:200]!r}")

    def _request(self, frames: list[bytes], timeout: float | None = REPLY_TIMEOUT) -> bytes:
        self.flush()
        self.zmq_socket.send_multipart([b"", *frames])
        return self._reply(timeout)

    def send(self, command) -> None:
        """Record one meshcat command and pass it to the server, if there is one."""
        lowered = command.lower()
        packed = umsgpack.packb(lowered)
        self.record.apply(lowered, packed)
        if self.zmq_socket is not None:
            kind = lowered["type"].encode("utf-8")
            path = lowered.get("path", "").encode("utf-8")
            self.zmq_socket.send_multipart([b"", kind, path, packed])
            self._in_flight += 1
            if self._in_flight >= self.MAX_IN_FLIGHT:
                self.flush()

    def get_scene(self) -> str:
        """The server's own static HTML of its scene (needs a server)."""
        if self.zmq_socket is None:
            raise ViewerError("no meshcat server: this viewer was made with server=False")
        return self._request([b"get_scene"]).decode("utf-8")

    def wait(self, timeout: float | None = None) -> str:
        """Wait until a browser is connected to the server (``timeout`` in [s])."""
        if self.zmq_socket is None:
            raise ViewerError("no meshcat server: this viewer was made with server=False")
        return self._request([b"wait"], timeout=timeout).decode("utf-8")

    def open(self) -> None:
        """Open the viewer's page in the web browser."""
        if self.web_url is not None:
            webbrowser.open(self.web_url, new=2)

    def close(self) -> None:
        """Send what is pending and close the connection to the server."""
        if self.zmq_socket is not None:
            with contextlib.suppress(ViewerError):
                self.flush(timeout=5.0)
            self.zmq_socket.close()
            self.zmq_socket = None
