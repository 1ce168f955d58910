#!/usr/bin/env python3
"""Compares two characters vertex by vertex, for tests/cli/import_cli_test.sh.

  compare_meshes.py obj A.obj B.obj TOLERANCE
      The `v` lines of A and B, object after object (matched by their `o` name,
      else in order), must agree within TOLERANCE times B's size (the diagonal
      of its bounding box). Prints the largest difference, relative to that size.
  compare_meshes.py rest A.glb B.glb TOLERANCE
      The same for the POSITION accessors of every mesh primitive (the bind
      pose), mesh by mesh in file order.
  compare_meshes.py counts A.glb
      Prints "VERTICES WEIGHTED_JOINTS": POSITION counts of the primitives, and
      how many distinct joints of each primitive carry a non-zero weight, summed.
  compare_meshes.py size A.glb
      Prints the diagonal of the bounding box of every POSITION accessor.
Exit 0 when the comparison holds, 1 when it does not, 2 on unreadable input.
"""
import json
import math
import struct
import sys


def read_glb(path):
    data = open(path, 'rb').read()
    if data[:4] != b'glTF':
        sys.exit(f'{path}: not a GLB file')
    length = struct.unpack_from('<I', data, 12)[0]
    doc = json.loads(data[20:20 + length])
    rest = 20 + length
    bin_chunk = b''
    if rest + 8 <= len(data):
        bin_length = struct.unpack_from('<I', data, rest)[0]
        bin_chunk = data[rest + 8:rest + 8 + bin_length]
    return doc, bin_chunk


FORMATS = {5120: 'b', 5121: 'B', 5122: 'h', 5123: 'H', 5125: 'I', 5126: 'f'}
WIDTH = {'SCALAR': 1, 'VEC2': 2, 'VEC3': 3, 'VEC4': 4, 'MAT4': 16}


def accessor(doc, bin_chunk, index):
    a = doc['accessors'][index]
    view = doc['bufferViews'][a['bufferView']]
    fmt = FORMATS[a['componentType']]
    width = WIDTH[a['type']]
    size = struct.calcsize(fmt)
    stride = view.get('byteStride', size * width)
    base = view.get('byteOffset', 0) + a.get('byteOffset', 0)
    return [struct.unpack_from('<' + fmt * width, bin_chunk, base + i * stride)
            for i in range(a['count'])]


def primitives(doc):
    for mesh in doc.get('meshes', []):
        for primitive in mesh['primitives']:
            yield mesh.get('name', ''), primitive


def diagonal(points):
    if not points:
        return 0.0
    lo = [min(p[i] for p in points) for i in range(3)]
    hi = [max(p[i] for p in points) for i in range(3)]
    return math.dist(lo, hi)


def read_obj(path):
    objects = []
    for line in open(path):
        if line.startswith('o '):
            objects.append((line[2:].strip(), []))
        elif line.startswith('v '):
            if not objects:
                objects.append(('', []))
            objects[-1][1].append(tuple(float(x) for x in line.split()[1:4]))
    return objects


def pair_up(a, b, what):
    """Pairs objects by name when every name is unique and shared, else in order."""
    names_a = [n for n, _ in a]
    names_b = [n for n, _ in b]
    if len(set(names_a)) == len(names_a) and sorted(names_a) == sorted(names_b):
        lookup = dict(b)
        return [(n, pa, lookup[n]) for n, pa in a]
    if len(a) != len(b):
        print(f'{what}: {len(a)} objects against {len(b)}')
        sys.exit(1)
    return [(na, pa, pb) for (na, pa), (_, pb) in zip(a, b)]


def compare(pairs, tolerance, what):
    size = diagonal([p for _, _, pb in pairs for p in pb])
    worst = 0.0
    for name, pa, pb in pairs:
        if len(pa) != len(pb):
            print(f'{what}: {name}: {len(pa)} vertices against {len(pb)}')
            sys.exit(1)
        for p, q in zip(pa, pb):
            worst = max(worst, max(abs(x - y) for x, y in zip(p, q)))
    relative = worst / size if size > 0 else worst
    print(f'{what}: largest difference {worst:.3g} = {relative:.3g} of the size {size:.4g}')
    sys.exit(0 if relative <= tolerance else 1)


def main():
    mode = sys.argv[1]
    if mode == 'obj':
        a, b = read_obj(sys.argv[2]), read_obj(sys.argv[3])
        compare(pair_up(a, b, sys.argv[2]), float(sys.argv[4]), sys.argv[2])
    elif mode == 'rest':
        objects = []
        for path in sys.argv[2:4]:
            doc, bin_chunk = read_glb(path)
            objects.append([(name, accessor(doc, bin_chunk, p['attributes']['POSITION']))
                            for name, p in primitives(doc)])
        compare(pair_up(objects[0], objects[1], sys.argv[2]), float(sys.argv[4]), sys.argv[2])
    elif mode == 'counts':
        doc, bin_chunk = read_glb(sys.argv[2])
        vertices = 0
        joints = 0
        for _, p in primitives(doc):
            vertices += doc['accessors'][p['attributes']['POSITION']]['count']
            used = set()
            for n in range(2):
                if f'JOINTS_{n}' not in p['attributes']:
                    continue
                js = accessor(doc, bin_chunk, p['attributes'][f'JOINTS_{n}'])
                ws = accessor(doc, bin_chunk, p['attributes'][f'WEIGHTS_{n}'])
                for j, w in zip(js, ws):
                    used.update(j[i] for i in range(4) if w[i] > 0)
            joints += len(used)
        print(vertices, joints)
    elif mode == 'size':
        doc, bin_chunk = read_glb(sys.argv[2])
        points = [q for _, p in primitives(doc)
                  for q in accessor(doc, bin_chunk, p['attributes']['POSITION'])]
        print(f'{diagonal(points):.6g}')
    else:
        sys.exit(f'unknown mode {mode}')


if __name__ == '__main__':
    main()
