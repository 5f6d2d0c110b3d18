// The page around the app's wasm: one `window.fallgen` that outlives the instance behind it,
// a fresh instance after a panic (src/app/page.rs says why a restart), and the offline cache.
// A classic script, loaded before Trunk's module script starts the first instance.
'use strict';
(() => {
  /** The running instance's API (a wasm-bindgen `FallgenApi`), null while none runs. */
  let api = null;
  /** Calls made while no instance runs, made when one attaches. */
  let waiting = [];
  /** `generate()` calls in flight: each answers once, from its instance or from a restart. */
  const inFlight = new Set();
  /** What the running instance last said is on screen (src/app/page.rs `keep`). */
  let kept = null;
  /** What was on screen when the last instance stopped, for the next one to show again. It is
   * taken when the restart begins: the new instance may make its link's fall (and say so) in
   * its first frame, before it attaches. */
  let restore = null;
  let restarts = 0;
  const startedAt = [];
  window.fallgenGeneration = 0;

  window.fallgenAttach = (instanceApi) => {
    const generation = window.fallgenGeneration;
    // Called from inside the instance as it starts: the calls wait for it to return.
    setTimeout(() => {
      if (generation !== window.fallgenGeneration) return;
      api = instanceApi;
      const calls = waiting;
      waiting = [];
      for (const call of calls) call();
      // After a restart, what was on screen comes back (a generated fall comes back by itself:
      // the address makes it again).
      const show = restore;
      restore = null;
      if (show) {
        if (show.kind === 'file') api.openFile({ name: show.name, bytes: show.bytes });
        else if (show.kind === 'trial') api.loadTrial(show.name);
        else if (show.kind === 'demo') api.showDemo();
      }
    }, 0);
  };
  window.fallgenKeep = (what) => { kept = what; };

  /** Where Trunk put the app's JavaScript and wasm (its preload links, or its start script). */
  function appUrls() {
    const js = document.querySelector('link[rel="modulepreload"][href$=".js"]')?.href;
    const wasm = document.querySelector('link[rel="preload"][href$=".wasm"]')?.href;
    if (js && wasm) return { js, wasm };
    for (const s of document.querySelectorAll('script[type="module"]')) {
      const j = s.textContent.match(/from\s+'([^']+\.js)'/);
      const w = s.textContent.match(/module_or_path:\s*'([^']+\.wasm)'/);
      if (j && w) return { js: new URL(j[1], location.href).href, wasm: new URL(w[1], location.href).href };
    }
    return null;
  }

  function stopped(text) {
    const status = document.getElementById('status');
    if (status) {
      status.textContent = text;
      status.className = 'error';
    }
  }

  async function restart(message) {
    restore = kept;
    restarts += 1;
    window.fallgenGeneration = restarts;
    window.fallgenRestarted = message;
    // Three panics within a minute: starting again would only fail again.
    const now = Date.now();
    startedAt.push(now);
    while (startedAt.length && startedAt[0] < now - 60000) startedAt.shift();
    if (startedAt.length >= 3) {
      stopped(`fallgen stopped on an internal error three times in a minute (${message}). The link in the address bar still holds the fall: reload the page to go on.`);
      return;
    }
    // Let the trap unwind out of the instance that panicked before anything else runs.
    await new Promise((ok) => setTimeout(ok, 0));
    // A fresh canvas: the old one's GPU context belongs to the instance that stopped.
    const old = document.getElementById('fallgen_canvas');
    const canvas = old.cloneNode(false);
    old.replaceWith(canvas);
    const urls = appUrls();
    try {
      if (!urls) throw new Error('the page does not say where the app is');
      // A new module record (the query makes it one) gives a new instance with fresh memory.
      const glue = await import(`${urls.js}?restart=${restarts}`);
      await glue.default({ module_or_path: urls.wasm });
    } catch (e) {
      stopped(`fallgen stopped on an internal error (${message}) and could not start again (${e}). Reload the page: the link in the address bar still holds the fall.`);
    }
  }

  window.fallgenPanicked = (panic, generation) => {
    const message = String(panic).replace(/\s+/g, ' ');
    // Only the running instance's panic counts (an older one's listeners may still fire).
    if (generation !== window.fallgenGeneration) return;
    api = null;
    for (const call of inFlight) {
      call.answer({
        error: `fallgen stopped on an internal error (${message}) and is starting again; call again once it is ready`,
        restarted: true,
        notices: [],
      });
    }
    inFlight.clear();
    restart(message);
  };

  /** A method of the running instance, or, while none runs, what waiting for one gives. */
  function method(name) {
    if (name === 'generate') {
      return (...args) => new Promise((resolve) => {
        const call = { answer: resolve };
        inFlight.add(call);
        const run = () => {
          api.generate(...args).then((answer) => {
            if (inFlight.delete(call)) resolve(answer);
          });
        };
        if (api) run(); else waiting.push(run);
      });
    }
    if (name === 'state') {
      return () => {
        if (!api) return { ready: false, restarts };
        const s = api.state();
        if (s && typeof s === 'object') s.restarts = restarts;
        return s;
      };
    }
    return (...args) => {
      if (!api) return false;
      try {
        return api[name](...args);
      } catch (e) {
        // The instance trapped inside this call: the restart is under way.
        if (api === null) return false;
        throw e;
      }
    };
  }

  /** A store of this browser's IndexedDB (a database of one object store of the same name). */
  const openStore = (name) => new Promise((ok, fail) => {
    const r = indexedDB.open(`fallgen-${name}`, 1);
    r.onupgradeneeded = () => r.result.createObjectStore(name);
    r.onsuccess = () => ok(r.result);
    r.onerror = () => fail(r.error);
  });
  const inStore = async (name, mode, act) => {
    const db = await openStore(name);
    try {
      return await new Promise((ok, fail) => {
        const t = db.transaction(name, mode);
        const r = act(t.objectStore(name));
        t.oncomplete = () => ok(r.result);
        t.onerror = () => fail(t.error);
        t.onabort = () => fail(t.error ?? new Error('the store refused it (is the disk full?)'));
      });
    } finally {
      db.close();
    }
  };
  /** The person's own models, kept for offline use: id -> {name, json, bin}. */
  window.fallgenModels = {
    put: (id, record) => inStore('models', 'readwrite', (s) => s.put(record, id)),
    /** The record, or undefined when this browser does not keep the model. */
    get: (id) => inStore('models', 'readonly', (s) => s.get(id)),
  };
  /** The person's labelled falls (*my falls*): id -> {id, origin, saved, entry, npz}. */
  window.fallgenFalls = {
    put: (id, record) => inStore('falls', 'readwrite', (s) => s.put(record, id)),
    all: () => inStore('falls', 'readonly', (s) => s.getAll()),
    remove: (id) => inStore('falls', 'readwrite', (s) => s.delete(id)),
  };

  window.fallgen = new Proxy({}, {
    get(_, name) {
      if (typeof name !== 'string' || name === 'then') return undefined;
      return method(name);
    },
  });

  // Offline after one visit (www/sw.js). The worker is registered once the first fall is on
  // screen (or 20 s after the page started without one), so that it copies what the page has
  // already fetched from the HTTP cache instead of downloading it all a second time beside
  // the page. A page opened from disk has no service worker.
  let offline = false;
  const keepOffline = () => {
    if (offline || !('serviceWorker' in navigator) || !location.protocol.startsWith('http')) return;
    offline = true;
    navigator.serviceWorker.register('sw.js').catch((e) => console.warn('fallgen: no offline cache:', e));
  };
  window.fallgenFirstFall = keepOffline;
  setTimeout(keepOffline, 20000);
})();
