//! `scenegen [DIR]`: writes every scene of `radray_scenegen::scenes` into DIR (default `scenes/`).

use std::path::PathBuf;

fn main() {
    // `radray-scenegen office ROOMS_X ROOMS_Z SHELVES BOOKS_PER_SHELF PLANTS OUT.glb [DESKS]`: an
    // office of any size (2 desks a room unless DESKS says otherwise) (scripts/hierarchy-scaling.sh measures the hierarchy on a series of them).
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("office") {
        let n = |k: usize| args.get(k).and_then(|v| v.parse::<u32>().ok()).unwrap_or_else(|| {
            eprintln!("usage: radray-scenegen office ROOMS_X ROOMS_Z SHELVES BOOKS_PER_SHELF PLANTS OUT.glb [DESKS]");
            std::process::exit(1)
        });
        let spec = radray_scenegen::office::OfficeSpec { rooms_x: n(2), rooms_z: n(3), shelves_per_room: n(4), books_per_shelf: n(5), desks_per_room: args.get(8).and_then(|v| v.parse().ok()).unwrap_or(2), round_tables: true, plants_per_room: n(6), specular: false };
        let Some(out) = args.get(7) else {
            eprintln!("usage: radray-scenegen office ROOMS_X ROOMS_Z SHELVES BOOKS_PER_SHELF PLANTS OUT.glb [DESKS]");
            std::process::exit(1)
        };
        if let Err(e) = std::fs::write(out, radray_scenegen::office::office_with(spec).to_glb()) {
            eprintln!("scenegen: cannot write {out}: {e}");
            std::process::exit(1);
        }
        return;
    }
    // `radray-scenegen random SEED OUT.glb [FEATURE,...]`: a room of the differential harness
    // (scripts/differential.py), its features drawn from the seed or given; prints them as JSON.
    if args.get(1).map(String::as_str) == Some("random") {
        let usage = || -> ! {
            eprintln!("usage: radray-scenegen random SEED OUT.glb [FEATURE,...]\nfeatures:");
            for (name, what) in radray_scenegen::random::FEATURES {
                eprintln!("  {name}: {what}");
            }
            std::process::exit(1)
        };
        let (Some(seed), Some(out)) = (args.get(2).and_then(|s| s.parse::<u64>().ok()), args.get(3)) else { usage() };
        let generated = match args.get(4) {
            Some(list) => {
                let names: Vec<&str> = list.split(',').filter(|s| !s.is_empty()).collect();
                if let Some(bad) = names.iter().find(|n| !radray_scenegen::random::is_feature(n)) {
                    eprintln!("scenegen: unknown feature '{bad}'");
                    usage()
                }
                radray_scenegen::random::scene_with(seed, &names)
            }
            None => radray_scenegen::random::random_scene(seed),
        };
        if let Err(e) = std::fs::write(out, generated.builder.to_glb()) {
            eprintln!("scenegen: cannot write {out}: {e}");
            std::process::exit(1);
        }
        println!("{}", serde_json::json!({"seed": seed, "features": generated.features}));
        return;
    }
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
