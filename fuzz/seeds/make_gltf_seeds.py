#!/usr/bin/env python3
"""Writes the hand-made glTF seeds of gltf_load (run from fuzz/; the output
is committed, this script is kept to show what each seed exercises)."""
import base64, json, struct, zlib

OUT = "seeds/gltf_load/"

def uri(b):
    return "data:application/octet-stream;base64," + base64.b64encode(b).decode()

def png(w, h, rgba):
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
    raw = b"".join(b"\0" + bytes(rgba[y * w * 4:(y + 1) * w * 4]) for y in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))

def write(name, doc):
    with open(OUT + name, "w") as f:
        json.dump(doc, f, separators=(",", ":"))

# 1. One translucent triangle, u16 indices, no normals (computed at load).
pos = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
idx = struct.pack("<3H", 0, 1, 2) + b"\0\0"
buf = pos + idx
tri = {
    "asset": {"version": "2.0"},
    "buffers": [{"byteLength": len(buf), "uri": uri(buf)}],
    "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
    "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
        {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"},
    ],
    "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 0.2, 0.1, 0.5]}, "alphaMode": "BLEND", "doubleSided": True}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
    "nodes": [{"mesh": 0}],
    "scenes": [{"nodes": [0]}],
    "scene": 0,
}
write("triangle.gltf", tri)

# 2. The same triangle as GLB (JSON chunk + BIN chunk).
glb_doc = json.loads(json.dumps(tri))
glb_doc["buffers"] = [{"byteLength": len(buf)}]
j = json.dumps(glb_doc, separators=(",", ":")).encode()
j += b" " * (-len(j) % 4)
b = buf + b"\0" * (-len(buf) % 4)
body = struct.pack("<I4s", len(j), b"JSON") + j + struct.pack("<I4s", len(b), b"BIN\0") + b
with open(OUT + "triangle.glb", "wb") as f:
    f.write(b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body)

# 3. A strip of four vertices with normals, under a mirrored, rotated parent
#    node, seen by a perspective camera; absorbing, transmissive material.
pos = struct.pack("<12f", -1, -1, 0, 1, -1, 0, -1, 1, 0, 1, 1, 0.5)
nor = struct.pack("<12f", *([0, 0, 1] * 3), 0, 0, 0)
buf = pos + nor
strip = {
    "asset": {"version": "2.0"},
    "extensionsUsed": ["KHR_materials_volume", "KHR_materials_transmission"],
    "buffers": [{"byteLength": len(buf), "uri": uri(buf)}],
    "bufferViews": [{"buffer": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 48}],
    "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, 0], "max": [1, 1, 0.5]},
        {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
    ],
    "materials": [{
        "name": "glass",
        "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.9, 1, 0.3], "metallicFactor": 0.2, "roughnessFactor": 0.4},
        "alphaMode": "BLEND",
        "extensions": {
            "KHR_materials_volume": {"thicknessFactor": 0.5, "attenuationDistance": 2, "attenuationColor": [0.5, 0.8, 0]},
            "KHR_materials_transmission": {"transmissionFactor": 0.5},
        },
    }],
    "meshes": [{"name": "strip", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "mode": 5, "material": 0}]}],
    "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],
    "nodes": [
        {"children": [1], "scale": [-1, 1, 1], "rotation": [0, 0.3826834, 0, 0.9238795]},
        {"mesh": 0, "translation": [0, 0, -1]},
        {"camera": 0, "translation": [0, 0, 4]},
    ],
    "scenes": [{"nodes": [0, 2]}],
}
write("strip_camera_volume.gltf", strip)

# 4. A textured quad (2x2 PNG, mirrored sampler), vertex colours, an opaque
#    masked material, unlit extension.
pos = struct.pack("<12f", 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0)
uv = struct.pack("<8f", 0, 0, 2, 0, 2, 2, 0, 2)
col = struct.pack("<16f", *([1, 1, 1, 1] * 2), *([1, 0.5, 0.5, 0.2] * 2))
idx = struct.pack("<6B", 0, 1, 2, 0, 2, 3) + b"\0\0"
img = png(2, 2, [255, 0, 0, 255, 0, 255, 0, 128, 0, 0, 255, 255, 255, 255, 255, 0])
buf = pos + uv + col + idx
tex = {
    "asset": {"version": "2.0"},
    "extensionsUsed": ["KHR_materials_unlit"],
    "buffers": [{"byteLength": len(buf), "uri": uri(buf)}],
    "bufferViews": [
        {"buffer": 0, "byteLength": 48},
        {"buffer": 0, "byteOffset": 48, "byteLength": 32},
        {"buffer": 0, "byteOffset": 80, "byteLength": 64},
        {"buffer": 0, "byteOffset": 144, "byteLength": 6},
    ],
    "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
        {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
        {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC4"},
        {"bufferView": 3, "componentType": 5121, "count": 6, "type": "SCALAR"},
    ],
    "images": [{"uri": "data:image/png;base64," + base64.b64encode(img).decode()}],
    "samplers": [{"wrapS": 33648, "wrapT": 33071}],
    "textures": [{"source": 0, "sampler": 0}],
    "materials": [
        {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}, "alphaMode": "MASK", "alphaCutoff": 0.3,
         "extensions": {"KHR_materials_unlit": {}}},
    ],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1, "COLOR_0": 2}, "indices": 3, "material": 0}]}],
    "nodes": [{"mesh": 0, "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -2, 1]}],
}
write("textured_mask.gltf", tex)

# 5. Quantized: normalized signed byte positions (stride 4), a triangle fan,
#    no material, and a POINTS primitive that is skipped.
pos = struct.pack("<16b", 0, 0, 0, 0, 127, 0, 0, 0, 127, 127, 0, 0, 0, 127, 10, 0)
quant = {
    "asset": {"version": "2.0"},
    "extensionsUsed": ["KHR_mesh_quantization"],
    "extensionsRequired": ["KHR_mesh_quantization"],
    "buffers": [{"byteLength": len(pos), "uri": uri(pos)}],
    "bufferViews": [{"buffer": 0, "byteLength": 16, "byteStride": 4}],
    "accessors": [{"bufferView": 0, "componentType": 5120, "normalized": True, "count": 4, "type": "VEC3",
                   "min": [0, 0, 0], "max": [1, 1, 0.08]}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "mode": 6}, {"attributes": {"POSITION": 0}, "mode": 0}]}],
    "nodes": [{"mesh": 0}],
}
write("quantized_fan.gltf", quant)
