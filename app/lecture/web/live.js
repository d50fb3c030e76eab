// shadelab live views: each <div class="live"> draws its figure's scene in WebGL2 with the
// renderer's own GLSL ES 3.00 programs (embedded as JSON by app/lecture/live.py). Plain
// JavaScript, no build step, no library. What the orbit changes (view matrix, eye-space
// lights, model-view, normal matrix) is computed here in float64 as app/scene/frame.py
// does; everything else (meshes, products, programs) comes from Python unchanged.
//
// Each canvas carries data-figure, data-drawn="1" after its first frame, and
// data-error="message" when WebGL2 (or a program) is unavailable; the static panels stay.
(function () {
  'use strict';

  // ---------------------------------------------------------------- float64 matrices
  // 4x4 column-major arrays (m[col * 4 + row]), as GL wants them.
  function mul(a, b) {
    var out = new Float64Array(16);
    for (var c = 0; c < 4; c++) {
      for (var r = 0; r < 4; r++) {
        var s = 0;
        for (var k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
        out[c * 4 + r] = s;
      }
    }
    return out;
  }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) {
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  }
  function unit(v) {  // frame.py _unit: scaled by the largest component first
    var peak = Math.max(Math.abs(v[0]), Math.abs(v[1]), Math.abs(v[2]));
    if (!(peak > 0)) return v.slice();
    var u = [v[0] / peak, v[1] / peak, v[2] / peak], n = Math.sqrt(dot(u, u));
    return [u[0] / n, u[1] / n, u[2] / n];
  }
  function lookAt(eye, target, up) {  // gluLookAt, as transforms.look_at (pyrr)
    var f = unit(sub(target, eye)), s = unit(cross(f, up)), u = unit(cross(s, f));
    return new Float64Array([s[0], u[0], -f[0], 0, s[1], u[1], -f[1], 0, s[2], u[2], -f[2], 0,
      -dot(s, eye), -dot(u, eye), dot(f, eye), 1]);
  }
  function perspective(fovY, aspect, near, far) {  // gluPerspective, as transforms.perspective
    var ymax = near * Math.tan(fovY * Math.PI / 360), xmax = ymax * aspect;
    return new Float64Array([near / xmax, 0, 0, 0, 0, near / ymax, 0, 0,
      0, 0, -(far + near) / (far - near), -1, 0, 0, -2 * far * near / (far - near), 0]);
  }
  function apply(m, p, w) {
    return [m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12] * w,
      m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13] * w,
      m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14] * w];
  }
  function normalMatrix(mv, mirrored) {  // transforms.normal_matrix: cofactor, sign, / peak
    var a = [mv[0], mv[1], mv[2]], b = [mv[4], mv[5], mv[6]], c = [mv[8], mv[9], mv[10]];
    var cols = [cross(b, c), cross(c, a), cross(a, b)], out = new Float64Array(9), peak = 0;
    for (var i = 0; i < 9; i++) {
      out[i] = cols[Math.floor(i / 3)][i % 3] * (mirrored ? -1 : 1);
      peak = Math.max(peak, Math.abs(out[i]));
    }
    for (i = 0; i < 9; i++) out[i] = peak > 0 ? out[i] / peak : (i % 4 === 0 ? 1 : 0);
    return out;
  }
  function rotate(v, axis, angle) {  // Rodrigues
    var k = unit(axis), c = Math.cos(angle), s = Math.sin(angle), kv = cross(k, v), d = dot(k, v);
    return [0, 1, 2].map(function (i) { return v[i] * c + kv[i] * s + k[i] * d * (1 - c); });
  }

  // ---------------------------------------------------------------- GL objects
  function bytes(b64) {
    var bin = atob(b64), out = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out.buffer;
  }
  function compile(gl, source) {
    function stage(type, text) {
      var s = gl.createShader(type);
      gl.shaderSource(s, text);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(source.name + ': ' + gl.getShaderInfoLog(s));
      return s;
    }
    var p = gl.createProgram();
    gl.attachShader(p, stage(gl.VERTEX_SHADER, source.vs));
    gl.attachShader(p, stage(gl.FRAGMENT_SHADER, source.fs));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(source.name + ': ' + gl.getProgramInfoLog(p));
    p.uniforms = {};
    var n = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
    for (var i = 0; i < n; i++) {
      var name = gl.getActiveUniform(p, i).name.replace(/\[0\]$/, '');
      p.uniforms[name] = gl.getUniformLocation(p, name);
    }
    return p;
  }
  function buffer(gl, target, data) {
    var b = gl.createBuffer();
    gl.bindBuffer(target, b);
    gl.bufferData(target, data, gl.STATIC_DRAW);
    return b;
  }
  // The flat layout (gpu_mesh.flat_layout's content, unshared): every corner of face f
  // carries the point and unit normal f is lit with (app/geometry/faces.py lit_faces,
  // computed in Python and embedded), so whichever corner provokes, the face is lit once.
  function flatLayout(pos, idx, at, normal) {
    var faces = idx.length / 3, out = new Float32Array(faces * 27);
    for (var f = 0; f < faces; f++) {
      var centre = [at[3 * f], at[3 * f + 1], at[3 * f + 2]];
      var n = [normal[3 * f], normal[3 * f + 1], normal[3 * f + 2]];
      for (var k = 0; k < 3; k++) {
        var i = idx[3 * f + k];
        out.set([pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]].concat(centre, n), (3 * f + k) * 9);
      }
    }
    return out;
  }
  function meshVaos(gl, o) {
    var pos = new Float32Array(bytes(o.positions)), nor = new Float32Array(bytes(o.normals));
    var idx = o.wide ? new Uint32Array(bytes(o.indices)) : new Uint16Array(bytes(o.indices));
    return {count: idx.length, type: o.wide ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT,
      pos: buffer(gl, gl.ARRAY_BUFFER, pos), nor: buffer(gl, gl.ARRAY_BUFFER, nor),
      idx: buffer(gl, gl.ELEMENT_ARRAY_BUFFER, idx),
      flat: buffer(gl, gl.ARRAY_BUFFER, flatLayout(pos, idx, new Float32Array(bytes(o.face_points)),
                                                   new Float32Array(bytes(o.face_normals)))),
      vaos: {}};
  }
  function vao(gl, m, program, flat) {  // one per (mesh, program), attributes the program has
    if (m.vaos[program.id]) return m.vaos[program.id];
    var a = gl.createVertexArray();
    gl.bindVertexArray(a);
    function attrib(name, buf, size, stride, offset) {
      var loc = gl.getAttribLocation(program, name);
      if (loc < 0) return;
      gl.bindBuffer(gl.ARRAY_BUFFER, buf);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, gl.FLOAT, false, stride, offset);
    }
    if (flat) {
      attrib('in_position', m.flat, 3, 36, 0);
      attrib('in_center', m.flat, 3, 36, 12);
      attrib('in_face_normal', m.flat, 3, 36, 24);
    } else {
      attrib('in_position', m.pos, 3, 12, 0);
      attrib('in_normal', m.nor, 3, 12, 0);
      gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, m.idx);
    }
    gl.bindVertexArray(null);
    m.vaos[program.id] = a;
    return a;
  }

  // ---------------------------------------------------------------- one live view
  function View(root) {
    var data = JSON.parse(root.querySelector('script[type="application/json"]').textContent);
    var canvas = root.querySelector('canvas');
    this.root = root; this.data = data; this.canvas = canvas;
    this.state = {variant: data.default, mode: data.variants[data.default].mode, shininess: 1, yaw: 0, pitch: 0,
      lightYaw: 0, lightPitch: 0, wrong: false};
    var gl = canvas.getContext('webgl2', {antialias: false, alpha: false, preserveDrawingBuffer: true});
    if (!gl) throw new Error('WebGL2 is not available in this browser');
    this.gl = gl;
    this.programs = data.programs.map(function (src, i) { var p = compile(gl, src); p.id = i; return p; });
    this.meshes = data.variants.map(function (v) { return v.objects.map(function (o) { return meshVaos(gl, o); }); });
    this.controls();
    this.orbit();
    this.draw();
    canvas.setAttribute('data-drawn', '1');
    root.setAttribute('data-drawn', '1');
  }

  View.prototype.camera = function () {  // the variant's camera, orbited about its target
    var v = this.data.variants[this.state.variant], c = v.camera;
    var back = sub(c.eye, c.target), up = c.up;
    var right = cross(unit(sub(c.target, c.eye)), up);
    back = rotate(back, up, this.state.yaw);
    back = rotate(back, rotate(right, up, this.state.yaw), this.state.pitch);
    return {eye: [c.target[0] + back[0], c.target[1] + back[1], c.target[2] + back[2]], target: c.target,
      up: up, c: c, right: right};
  };

  View.prototype.eyeLights = function (view, k, cam) {  // frame.light_to_eye, lights turned
    var s = this.state;
    return this.data.variants[s.variant].lights.map(function (l) {
      var p = l.position.slice(), d = l.direction.slice();
      var about = l.space === 'camera' ? [0, 0, 0] : cam.target;
      var yawAxis = l.space === 'camera' ? [0, 1, 0] : cam.up, pitchAxis = l.space === 'camera' ? [1, 0, 0] : cam.right;
      if (s.lightYaw || s.lightPitch) {
        p = sub(p, about);
        p = rotate(rotate(p, yawAxis, s.lightYaw), pitchAxis, s.lightPitch);
        p = [p[0] + about[0], p[1] + about[1], p[2] + about[2]];
        d = rotate(rotate(d, yawAxis, s.lightYaw), pitchAxis, s.lightPitch);
      }
      var m = l.space === 'camera' ? new Float64Array([k, 0, 0, 0, 0, k, 0, 0, 0, 0, k, 0, 0, 0, 0, 1]) : view;
      return {type: l.type, position: apply(m, p, 1), direction: unit(apply(m, d, 0)),
        attenuation: [l.attenuation[0], l.attenuation[1] / k, l.attenuation[2] / k / k],
        cutoff: l.cutoff, beam_width: l.beam_width};
    });
  };

  View.prototype.draw = function () {
    var gl = this.gl, s = this.state, v = this.data.variants[s.variant], size = this.data.size;
    var cam = this.camera(), k = v.eye_scale, c = cam.c;
    var view = mul(new Float64Array([k, 0, 0, 0, 0, k, 0, 0, 0, 0, k, 0, 0, 0, 0, 1]), lookAt(cam.eye, cam.target, cam.up));
    var proj = perspective(c.fov_y, size[0] / size[1], c.near * k, c.far * k);
    var lights = this.eyeLights(view, k, cam);
    gl.viewport(0, 0, size[0], size[1]);
    gl.clearColor(v.background[0], v.background[1], v.background[2], 1);
    gl.clearDepth(1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.depthFunc(gl.LEQUAL);
    gl.disable(gl.CULL_FACE);
    var self = this;
    v.objects.forEach(function (o, i) {
      var which = s.mode === 'phong' && s.wrong && o.programs.wrong !== undefined ? 'wrong' : s.mode;
      var p = self.programs[o.programs[which]], u = p.uniforms, m = self.meshes[s.variant][i];
      var mv = mul(view, new Float64Array(o.model));
      gl.useProgram(p);
      function set(name, fn, value) { if (u[name]) fn.call(gl, u[name], value); }
      set('u_mvp', function (l, x) { gl.uniformMatrix4fv(l, false, x); }, new Float32Array(mul(proj, mv)));
      set('u_model_view', function (l, x) { gl.uniformMatrix4fv(l, false, x); }, new Float32Array(mv));
      set('u_normal_matrix', function (l, x) { gl.uniformMatrix3fv(l, false, x); }, new Float32Array(normalMatrix(mv, o.mirrored)));
      set('u_winding', gl.uniform1f, o.mirrored ? -1 : 1);
      set('u_base', gl.uniform3fv, new Float32Array(o.base));
      set('u_shininess', gl.uniform1f, o.shininess * s.shininess);
      lights.forEach(function (l, j) {
        var pre = 'u_lights[' + j + '].';
        set(pre + 'type', gl.uniform1i, l.type);
        ['position', 'direction', 'attenuation'].forEach(function (n) { set(pre + n, gl.uniform3fv, new Float32Array(l[n])); });
        set(pre + 'cutoff', gl.uniform1f, l.cutoff);
        set(pre + 'beam_width', gl.uniform1f, l.beam_width);
        ['ambient', 'diffuse', 'specular'].forEach(function (n) {
          set('u_products[' + j + '].' + n, gl.uniform3fv, new Float32Array(o.products[j][n]));
        });
      });
      gl.frontFace(o.mirrored ? gl.CW : gl.CCW);
      gl.bindVertexArray(vao(gl, m, p, s.mode === 'flat'));
      if (s.mode === 'flat') gl.drawArrays(gl.TRIANGLES, 0, m.count);
      else gl.drawElements(gl.TRIANGLES, m.count, m.type, 0);
    });
    gl.bindVertexArray(null);
    gl.frontFace(gl.CCW);
    var wipe = this.root.querySelector('img.wipe');
    if (wipe.getAttribute('src') !== v.reference) wipe.setAttribute('src', v.reference);  // a variant's own
    this.root.querySelector('.about').textContent = 'wipe: ' + v.reference_about + (v.label ? ' · ' + v.label : '');
  };

  View.prototype.controls = function () {
    var self = this, root = this.root, d = this.data;
    function on(sel, ev, fn) { var e = root.querySelector(sel); if (e) e.addEventListener(ev, function () { fn(e); self.draw(); }); }
    root.querySelectorAll('button[data-mode]').forEach(function (b) {
      b.addEventListener('click', function () { self.setMode(b.getAttribute('data-mode')); });
    });
    this.canvas.addEventListener('keydown', function (e) {
      var mode = {f: 'flat', g: 'gouraud', p: 'phong'}[e.key];
      if (mode) self.setMode(mode);
      if (e.key === 'r') self.reset();
    });
    on('input[name="shininess"]', 'input', function (e) { self.state.shininess = Math.pow(2, parseFloat(e.value)); });
    on('input[name="light-yaw"]', 'input', function (e) { self.state.lightYaw = parseFloat(e.value) * Math.PI / 180; });
    on('input[name="light-pitch"]', 'input', function (e) { self.state.lightPitch = parseFloat(e.value) * Math.PI / 180; });
    on('input[name="variant"]', 'input', function (e) {
      self.state.variant = parseInt(e.value, 10);
      root.querySelector('.variant-label').textContent = d.variants[self.state.variant].label;
    });
    on('input[name="wrong"]', 'change', function (e) { self.state.wrong = e.checked; });
    on('input[name="wipe"]', 'input', function (e) {
      root.querySelector('img.wipe').style.clipPath = 'inset(0 ' + (100 - parseFloat(e.value)) + '% 0 0)';
    });
    on('button[name="reset"]', 'click', function () { self.reset(true); });
    this.setMode(this.state.mode);
  };

  View.prototype.setMode = function (mode) {
    this.state.mode = mode;
    this.root.querySelectorAll('button[data-mode]').forEach(function (b) {
      b.setAttribute('aria-pressed', String(b.getAttribute('data-mode') === mode));
    });
    this.draw();
  };

  View.prototype.reset = function (quiet) {
    this.state.yaw = this.state.pitch = 0;
    if (!quiet) this.draw();
  };

  View.prototype.orbit = function () {  // drag: turn the eye about the target
    var self = this, last = null;
    this.canvas.addEventListener('pointerdown', function (e) {
      last = [e.clientX, e.clientY];
      if (self.canvas.setPointerCapture && e.pointerId !== undefined) {
        try { self.canvas.setPointerCapture(e.pointerId); } catch (err) { void err; }
      }
    });
    this.canvas.addEventListener('pointermove', function (e) {
      if (!last) return;
      self.state.yaw -= (e.clientX - last[0]) * 0.01;
      self.state.pitch = Math.max(-1.4, Math.min(1.4, self.state.pitch - (e.clientY - last[1]) * 0.01));
      last = [e.clientX, e.clientY];
      self.draw();
    });
    ['pointerup', 'pointercancel'].forEach(function (ev) { self.canvas.addEventListener(ev, function () { last = null; }); });
  };

  function start() {
    document.querySelectorAll('div.live').forEach(function (root) {
      var canvas = root.querySelector('canvas');
      try {
        root.view = new View(root);
      } catch (err) {
        canvas.setAttribute('data-error', String(err && err.message || err));
        root.setAttribute('data-error', canvas.getAttribute('data-error'));
        root.classList.add('failed');
      }
    });
    document.body.setAttribute('data-live-ready', '1');
  }
  if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', start);
  else start();
})();
