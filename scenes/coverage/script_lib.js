// Used by script_file.x3d: a script in a local .js file.
// Spins the box about y (one turn per cycle) and counts up the key index.
function set_fraction(f, timestamp) {
    rotation = new SFRotation(0, 1, 0, 2 * Math.PI * f);
    step = Math.floor(f * 4);
}
function eventsProcessed() {
    stamp = Browser.getCurrentTime();
}
