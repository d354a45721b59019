//! `scenegen [DIR]`: writes every scene of `radray_scenegen::scenes` into DIR (default `scenes/`).

use std::path::PathBuf;

fn main() {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "scenes".into()));
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("scenegen: cannot create {}: {e}", dir.display());
        std::process::exit(1);
    }
    for (name, scene) in radray_scenegen::scenes::all() {
        let path = dir.join(name);
        let tmp = path.with_extension("glb.tmp");
        let result = std::fs::write(&tmp, scene.to_glb()).and_then(|_| std::fs::rename(&tmp, &path));
        match result {
            Ok(()) => println!("wrote {}", path.display()),
            Err(e) => {
                eprintln!("scenegen: cannot write {}: {e}", path.display());
                std::process::exit(1);
            }
        }
    }
}
