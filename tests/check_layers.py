#!/usr/bin/python3
"""The layer check: no file includes a header of a layer above its own (docs/architecture.md).

The build already refuses most such includes (each layer's headers are reached only through its
own include root, cmake/layers.cmake); this check reads the text, so it also sees what the
compiler cannot: a relative "../run/run.hpp", a layer that a CMakeLists.txt linked by mistake, a
GLSL shader that includes a C++ header. Usage: check_layers.py [ROOT]; --self-test runs it on a
small tree made in a temporary folder, once clean and once with a planted upward include, and
fails unless the second is caught.
"""
import os
import re
import sys
import tempfile

# Each layer and the layers it may include (besides itself); the closure is taken below.
LAYERS = {
    'core': [],
    'kernels': [],
    'scene': ['core', 'kernels'],
    'sim': ['scene'],
    'io': ['sim'],
    'run': ['io'],
    'mpi': ['sim'],
    'gpu': ['sim'],
    'render': ['run', 'gpu'],
    'sweep': ['run', 'render'],
    'app': ['sweep', 'mpi', 'gpu', 'render'],
}
# The generated header (build/generated/shoal/version.hpp) belongs to core.
GENERATED = {'shoal': 'core'}
SOURCES = ('.hpp', '.cpp', '.h', '.c', '.comp', '.glsl', '.inl')
INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]*"([^"]+)"', re.M)


def closure():
    seen = {}

    def below(layer):
        if layer not in seen:
            out = set()
            for d in LAYERS[layer]:
                out |= {d} | below(d)
            seen[layer] = out
        return seen[layer]

    return {layer: below(layer) | {layer} for layer in LAYERS}


def check(root):
    allowed = closure()
    problems = []
    files = 0
    for layer in LAYERS:
        top = os.path.join(root, layer)
        for dirpath, _, names in os.walk(top):
            for name in sorted(names):
                if not name.endswith(SOURCES):
                    continue
                path = os.path.join(dirpath, name)
                rel = os.path.relpath(path, root)
                files += 1
                with open(path, encoding='utf-8', errors='replace') as f:
                    text = f.read()
                for m in INCLUDE.finditer(text):
                    inc = m.group(1)
                    line = text.count('\n', 0, m.start()) + 1
                    if '/' not in inc and os.path.isfile(os.path.join(dirpath, inc)):
                        continue  # a file beside it (the shaders' *.glsl), the same layer
                    if inc.startswith('.') or '/' not in inc:
                        # A relative path hides which layer it reaches.
                        problems.append(f'{rel}:{line}: #include "{inc}": include by "<layer>/<file>"')
                        continue
                    target = inc.split('/', 1)[0]
                    target = GENERATED.get(target, target)
                    if target not in LAYERS:
                        problems.append(f'{rel}:{line}: #include "{inc}": {target}/ is not a layer')
                    elif target not in allowed[layer]:
                        problems.append(f'{rel}:{line}: #include "{inc}": {layer}/ may not include {target}/ '
                                        f'(a layer above it or beside it)')
    return files, problems


def self_test():
    with tempfile.TemporaryDirectory(prefix='shoal-layers-') as tmp:
        for layer in LAYERS:
            os.makedirs(os.path.join(tmp, layer))
        with open(os.path.join(tmp, 'sim', 'a.cpp'), 'w') as f:
            f.write('#include "sim/a.hpp"\n#include "scene/scene.hpp"\n#include "kernels/k.hpp"\n')
        files, problems = check(tmp)
        if problems:
            print('self-test: a clean tree was refused:', *problems, sep='\n  ')
            return 1
        with open(os.path.join(tmp, 'sim', 'b.cpp'), 'w') as f:
            f.write('#include "sim/b.hpp"\n\n#include "run/run.hpp"\n')
        with open(os.path.join(tmp, 'kernels', 'c.hpp'), 'w') as f:
            f.write('#include "../sim/fleet_state.hpp"\n')
        files, problems = check(tmp)
        want = ['sim/b.cpp:3:', 'kernels/c.hpp:1:']
        if len(problems) != 2 or not all(any(p.startswith(w) for p in problems) for w in want):
            print('self-test: the planted includes were not both caught:', problems)
            return 1
        print('self-test: a clean tree passes; both planted includes are refused:', *problems, sep='\n  ')
    return 0


def main():
    if sys.argv[1:] == ['--self-test']:
        return self_test()
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), '..')
    files, problems = check(root)
    for p in problems:
        print(p)
    if problems:
        print(f'check_layers: {len(problems)} include(s) break the layers, in {files} files')
        return 1
    print(f'check_layers: {files} files, every include within its layer or below')
    return 0


if __name__ == '__main__':
    sys.exit(main())
