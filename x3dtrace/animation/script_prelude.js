// The X3D ECMAScript binding (ISO/IEC 19777-1) as far as animation scripts use it:
// field value classes, Browser, and the glue x3dtrace.script drives.  Loaded into
// every fresh QuickJS context before the scene's script.  Names starting with "__"
// belong to x3dtrace.
"use strict";

// The runtime's own JSON, taken before any script runs: a script that replaces
// JSON.stringify or JSON.parse changes its own copy only.
const __stringify = JSON.stringify, __parse = JSON.parse;

function __vecClass(names, methods) {
    const cls = class {
        constructor(...values) {
            names.forEach((n, i) => { this[n] = values[i] === undefined ? 0 : Number(values[i]); });
        }
        toJSON() { return names.map(n => this[n]); }
        toString() { return names.map(n => this[n]).join(" "); }
    };
    names.forEach((n, i) => Object.defineProperty(cls.prototype, i, {
        get() { return this[n]; }, set(v) { this[n] = Number(v); }
    }));
    Object.assign(cls.prototype, methods || {});
    return cls;
}

function __vecMethods(make) {
    return {
        add(v) { return make(this.toJSON().map((a, i) => a + v.toJSON()[i])); },
        subtract(v) { return make(this.toJSON().map((a, i) => a - v.toJSON()[i])); },
        multiply(s) { return make(this.toJSON().map(a => a * s)); },
        divide(s) { return make(this.toJSON().map(a => a / s)); },
        negate() { return make(this.toJSON().map(a => -a)); },
        dot(v) { return this.toJSON().reduce((sum, a, i) => sum + a * v.toJSON()[i], 0); },
        length() { return Math.sqrt(this.dot(this)); },
        normalize() { const l = this.length(); return l > 0 ? this.divide(l) : make(this.toJSON()); },
    };
}

const SFVec2f = __vecClass(["x", "y"], __vecMethods(a => new SFVec2f(...a)));
const SFVec2d = __vecClass(["x", "y"], __vecMethods(a => new SFVec2d(...a)));
const SFVec3f = __vecClass(["x", "y", "z"], __vecMethods(a => new SFVec3f(...a)));
const SFVec3d = __vecClass(["x", "y", "z"], __vecMethods(a => new SFVec3d(...a)));
const SFVec4f = __vecClass(["x", "y", "z", "w"], __vecMethods(a => new SFVec4f(...a)));
const SFVec4d = __vecClass(["x", "y", "z", "w"], __vecMethods(a => new SFVec4d(...a)));
for (const cls of [SFVec3f, SFVec3d]) {
    cls.prototype.cross = function (v) {
        return new cls(this.y * v.z - this.z * v.y, this.z * v.x - this.x * v.z,
                       this.x * v.y - this.y * v.x);
    };
}

const SFColor = __vecClass(["r", "g", "b"], {
    getHSV() {
        const max = Math.max(this.r, this.g, this.b), min = Math.min(this.r, this.g, this.b);
        const d = max - min;
        let h = 0;
        if (d > 0) {
            if (max === this.r) h = ((this.g - this.b) / d) % 6;
            else if (max === this.g) h = (this.b - this.r) / d + 2;
            else h = (this.r - this.g) / d + 4;
            h *= Math.PI / 3;
            if (h < 0) h += 2 * Math.PI;
        }
        return [h, max > 0 ? d / max : 0, max];
    },
    setHSV(h, s, v) {
        const k = n => (n + h / (Math.PI / 3)) % 6;
        const f = n => v - v * s * Math.max(0, Math.min(k(n), 4 - k(n), 1));
        this.r = f(5); this.g = f(3); this.b = f(1);
    },
});
const SFColorRGBA = __vecClass(["r", "g", "b", "a"], {});

// Quaternions [x, y, z, w] behind SFRotation.
function __quat(x, y, z, angle) {
    const l = Math.hypot(x, y, z);
    if (l === 0) return [0, 0, 0, 1];
    const s = Math.sin(angle / 2) / l;
    return [x * s, y * s, z * s, Math.cos(angle / 2)];
}
function __qmul(a, b) {     // a then b, as SFRotation.multiply composes
    const [ax, ay, az, aw] = b, [bx, by, bz, bw] = a;
    return [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz];
}

class SFRotation {
    constructor(...a) {
        if (a.length === 2 && a[0] instanceof Object && a[1] instanceof Object) {
            // the rotation that turns vector a[0] into vector a[1]
            const f = a[0].normalize(), t = a[1].normalize();
            const axis = f.cross(t), c = Math.max(-1, Math.min(1, f.dot(t)));
            if (axis.length() > 1e-12) {
                [this.x, this.y, this.z] = axis.normalize().toJSON();
                this.angle = Math.acos(c);
            } else if (c > 0) {
                [this.x, this.y, this.z, this.angle] = [0, 0, 1, 0];
            } else {   // opposite: any axis perpendicular to f
                let p = f.cross(new SFVec3f(1, 0, 0));
                if (p.length() < 1e-6) p = f.cross(new SFVec3f(0, 1, 0));
                [this.x, this.y, this.z] = p.normalize().toJSON();
                this.angle = Math.PI;
            }
        } else if (a.length === 2) {
            [this.x, this.y, this.z] = a[0].toJSON();
            this.angle = Number(a[1]);
        } else {
            [this.x, this.y, this.z, this.angle] = [0, 0, 1, 0].map((d, i) =>
                a[i] === undefined ? d : Number(a[i]));
        }
    }
    static __fromQuat(q) {
        const w = Math.max(-1, Math.min(1, q[3])), s = Math.sqrt(1 - w * w);
        if (s < 1e-12) return new SFRotation(0, 0, 1, 0);
        return new SFRotation(q[0] / s, q[1] / s, q[2] / s, 2 * Math.acos(w));
    }
    __q() { return __quat(this.x, this.y, this.z, this.angle); }
    getAxis() { return new SFVec3f(this.x, this.y, this.z); }
    setAxis(v) { [this.x, this.y, this.z] = v.toJSON(); }
    inverse() { return new SFRotation(this.x, this.y, this.z, -this.angle); }
    multiply(r) { return SFRotation.__fromQuat(__qmul(this.__q(), r.__q())); }
    multVec(v) {
        const [x, y, z, w] = this.__q(), [vx, vy, vz] = v.toJSON();
        // v' = v + 2w (q × v) + 2 q × (q × v)
        const cx = y * vz - z * vy, cy = z * vx - x * vz, cz = x * vy - y * vx;
        const dx = y * cz - z * cy, dy = z * cx - x * cz, dz = x * cy - y * cx;
        return new v.constructor(vx + 2 * (w * cx + dx), vy + 2 * (w * cy + dy),
                                 vz + 2 * (w * cz + dz));
    }
    slerp(dest, t) {
        const a = this.__q();
        let b = dest.__q(), c = a.reduce((s, v, i) => s + v * b[i], 0);
        if (c < 0) { b = b.map(v => -v); c = -c; }
        if (c > 0.9995) {
            const q = a.map((v, i) => v + t * (b[i] - v)), l = Math.hypot(...q);
            return SFRotation.__fromQuat(q.map(v => v / l));
        }
        const th = Math.acos(c), s = Math.sin(th);
        const wa = Math.sin((1 - t) * th) / s, wb = Math.sin(t * th) / s;
        return SFRotation.__fromQuat(a.map((v, i) => wa * v + wb * b[i]));
    }
    toJSON() { return [this.x, this.y, this.z, this.angle]; }
    toString() { return this.toJSON().join(" "); }
}
["x", "y", "z", "angle"].forEach((n, i) => Object.defineProperty(SFRotation.prototype, i, {
    get() { return this[n]; }, set(v) { this[n] = Number(v); }
}));

class SFImage {
    constructor(width = 0, height = 0, comp = 0, array = []) {
        this.width = width; this.height = height; this.comp = comp;
        this.array = new MFInt32(...array);
    }
    toJSON() { return [this.width, this.height, this.comp, ...this.array]; }
}

function __mfClass(element) {
    return class extends Array {
        static get [Symbol.species]() { return Array; }
        constructor(...values) {
            super();
            for (const v of values) this.push(__coerce(element, v));
        }
    };
}
const MFBool = __mfClass("SFBool"), MFInt32 = __mfClass("SFInt32");
const MFFloat = __mfClass("SFFloat"), MFDouble = __mfClass("SFDouble");
const MFTime = __mfClass("SFTime"), MFString = __mfClass("SFString");
const MFVec2f = __mfClass("SFVec2f"), MFVec2d = __mfClass("SFVec2d");
const MFVec3f = __mfClass("SFVec3f"), MFVec3d = __mfClass("SFVec3d");
const MFVec4f = __mfClass("SFVec4f"), MFVec4d = __mfClass("SFVec4d");
const MFColor = __mfClass("SFColor"), MFColorRGBA = __mfClass("SFColorRGBA");
const MFRotation = __mfClass("SFRotation"), MFNode = __mfClass("SFNode");

const __SF = {SFVec2f, SFVec2d, SFVec3f, SFVec3d, SFVec4f, SFVec4d, SFColor, SFColorRGBA,
              SFRotation};
const __MF = {MFBool, MFInt32, MFFloat, MFDouble, MFTime, MFString, MFVec2f, MFVec2d,
              MFVec3f, MFVec3d, MFVec4f, MFVec4d, MFColor, MFColorRGBA, MFRotation, MFNode};

// A JSON value of field type t (as x3dtrace sends it) → the binding's object.
function __make(t, v) {
    if (t in __SF) return new __SF[t](...v);
    if (t in __MF) return new __MF[t](...v.map(e => __make("SF" + t.slice(2), e)));
    if (t === "SFNode") return v === null ? null : __node(v);
    if (t === "SFImage") return new SFImage(v[0], v[1], v[2], v.slice(3));
    return v;
}

// Whatever a script assigns → a value of field type t.
function __coerce(t, v) {
    if (t in __SF) {
        if (v instanceof __SF[t]) return v;
        if (v !== null && typeof v === "object" && typeof v.toJSON === "function") v = v.toJSON();
        if (Array.isArray(v)) return new __SF[t](...v);
        throw new TypeError("a " + t + " field cannot take " + String(v));
    }
    if (t in __MF) {
        if (v instanceof __MF[t]) return v;
        if (!Array.isArray(v)) v = [v];
        return new __MF[t](...v);
    }
    switch (t) {
        case "SFBool": return Boolean(v);
        case "SFInt32": return Math.trunc(Number(v)) | 0;
        case "SFFloat": case "SFDouble": case "SFTime": return Number(v);
        case "SFString": return String(v);
        case "SFNode": return v === undefined ? null : v;
    }
    return v;
}

// -- scene nodes seen through SFNode fields (directOutput) --------------------
// QuickJS cannot call back into Python while a time limit is set, so x3dtrace
// hands over the node fields a script reads before each call (__data); a read of a
// field not handed over is recorded in __missing and throws, and x3dtrace runs the
// timestamp's calls again in a fresh context with that field included.
let __data = {};               // serial → {field: {t, v} | null}
const __missing = [];
class __Miss extends Error {}
function __getfield(serial, name) {
    const fields = __data[serial];
    if (fields !== undefined && name in fields) return fields[name];
    __missing.push([serial, name]);
    throw new __Miss("x3dtrace: node field not yet available");
}

const __proxies = new Map();    // serial → {proxy, cache, before, dirty}
function __node(serial) {
    if (__proxies.has(serial)) return __proxies.get(serial).proxy;
    const cache = {}, before = {}, dirty = new Set();
    const read = (name) => {
        if (!(name in cache)) {
            const o = __getfield(serial, name);
            if (o === null) return undefined;
            cache[name] = {t: o.t, v: __make(o.t, o.v)};
            before[name] = __stringify(cache[name].v);
        }
        return cache[name];
    };
    const proxy = new Proxy({}, {
        get(_, name) {
            if (name === "toJSON") return () => serial;
            if (name === "getNodeName") return () => __getfield(serial, "__def").v;
            if (name === "getTypeName") return () => __getfield(serial, "__type").v;
            if (typeof name !== "string") return undefined;
            const entry = read(name);
            return entry === undefined ? undefined : entry.v;
        },
        set(_, name, value) {
            const entry = read(name);
            if (entry === undefined) throw new TypeError("the node has no field " + name);
            entry.v = __coerce(entry.t, value);
            dirty.add(name);
            return true;
        },
    });
    __proxies.set(serial, {proxy, cache, before, dirty});
    return proxy;
}

// Node fields the last call changed: [[serial, name, type, value], ...]; caches are
// dropped so the next call reads the values the events left.
function __flushNodes() {
    const out = [];
    for (const [serial, rec] of __proxies) {
        for (const name of Object.keys(rec.cache)) {
            const text = __stringify(rec.cache[name].v);
            if (rec.dirty.has(name) || text !== rec.before[name])
                out.push([serial, name, rec.cache[name].t, __parse(text)]);
        }
        for (const k of Object.keys(rec.cache)) delete rec.cache[k];
        rec.dirty.clear();
    }
    return out;
}

// -- the script's own fields ------------------------------------------------------
const __fields = {};          // name → {t, v, out}
const __sent = new Set();     // output fields assigned since the last __collect
const __snapshot = {};

function __declare(name, t, access, json) {
    const entry = __fields[name] = {t, v: __make(t, json), out: access !== "initializeOnly"};
    if (access === "inputOnly") return;
    Object.defineProperty(globalThis, name, {
        configurable: true, enumerable: true,
        get() { return entry.v; },
        set(value) { entry.v = __coerce(t, value); if (entry.out) __sent.add(name); },
    });
}

function __begin() {
    for (const name in __fields) if (__fields[name].out) __snapshot[name] = __stringify(__fields[name].v);
}

// Output events of the last call: {fields: [[name, value]], nodes: [...]}.
function __collect() {
    const fields = [];
    for (const name in __fields) {
        const e = __fields[name];
        if (!e.out) continue;
        const text = __stringify(e.v);
        if (__sent.has(name) || text !== __snapshot[name]) fields.push([name, __parse(text === undefined ? "null" : text)]);
    }
    __sent.clear();
    const out = __stringify({fields, nodes: __flushNodes(), missing: __missing,
                                printed: __printed});
    __missing.length = 0;
    __printed.length = 0;
    return out;
}

// Deliver one event to field `name`: an inputOutput field takes the value and
// its function set_<name> (if any) runs; an inputOnly field's function <name> runs,
// with (value, timestamp) as ISO/IEC 19777-1 says.
function __deliver(name, t, json, access, time) {
    __begin();
    const value = __make(t, json);
    let handler = globalThis[name];
    if (access === "inputOutput") {
        __fields[name].v = value;
        __snapshot[name] = __stringify(value);
        handler = globalThis["set_" + name];
    }
    if (typeof handler === "function") handler(value, time);
    return __collect();
}

function __callIf(fname, time) {
    __begin();
    if (typeof globalThis[fname] === "function") globalThis[fname](time);
    return __collect();
}

// -- the Browser object, the clock and the random numbers ----------------------------
// Set by x3dtrace before the script runs: __time (the frame's time), __seed.
const __printed = [];
const __print = (text) => { if (__printed.length < 1000) __printed.push(text); };
const __browserFunctions = {
    getName: () => "x3dtrace", getVersion: () => __version,
    getCurrentTime: () => __time, getCurrentSpeed: () => 0, getCurrentFrameRate: () => 0,
    getWorldURL: () => __worldURL,
    print: (...a) => __print(a.map(String).join(" ")),
    println: (...a) => __print(a.map(String).join(" ")),
};
const Browser = new Proxy(__browserFunctions, {
    get(target, name) {
        if (name in target) return target[name];
        if (name === "currentTime") return __time;
        if (name === "name") return "x3dtrace";
        if (name === "version") return __version;
        if (name === "currentSpeed" || name === "currentFrameRate") return 0;
        if (typeof name !== "string") return undefined;
        throw new TypeError("Browser." + name + " is not available in x3dtrace (an offline " +
                            "renderer runs no browser: scripts can only send events)");
    },
});
const print = Browser.print, trace = Browser.print;
const console = {log: Browser.print, warn: Browser.print, error: Browser.print};

function __install(time, seed, version, worldURL) {
    globalThis.__time = time;
    globalThis.__version = version;
    globalThis.__worldURL = worldURL;
    // xorshift32: the same numbers for the same frame, whatever ran before.
    let state = (seed >>> 0) || 0x9e3779b9;
    Math.random = () => {
        state ^= state << 13; state >>>= 0; state ^= state >>> 17; state ^= state << 5;
        state >>>= 0;
        return state / 4294967296;
    };
    const RealDate = Date;
    globalThis.Date = class extends RealDate {
        constructor(...a) { if (a.length === 0) super(__time * 1000); else super(...a); }
        static now() { return __time * 1000; }
    };
}

function __takeMissing() {
    const out = __stringify(__missing);
    __missing.length = 0;
    __printed.length = 0;
    return out;
}

// The runtime's functions cannot be replaced or redefined by a script (a script's
// `function __collect() {}` is a TypeError, an assignment does nothing).
["__vecClass", "__vecMethods", "__quat", "__qmul", "__mfClass", "__make", "__coerce",
 "__getfield", "__node", "__flushNodes", "__declare", "__begin", "__collect", "__deliver",
 "__callIf", "__install", "__takeMissing"].forEach(name => {
    if (Object.prototype.hasOwnProperty.call(globalThis, name))
        Object.defineProperty(globalThis, name, {writable: false, configurable: false});
});
