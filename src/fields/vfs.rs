//! The files a reader may see: the main file and its companions (GDAL's
//! virtual file systems). The command line implements [`Vfs`] over a folder;
//! [`ZipVfs`] is the inside of a `.zip`; [`MemVfs`] is for tests.

use super::FieldsError;
use std::collections::BTreeMap;

/// Names are `/`-separated paths relative to the set's root.
pub trait Vfs {
    /// Every file name in the set.
    fn list(&self) -> Vec<String>;
    /// The bytes of a file listed by [`Vfs::list`].
    fn read(&self, name: &str) -> Result<Vec<u8>, FieldsError>;

    /// The name of the file `name` in the folder of `beside`, compared
    /// without regard to case (ISOXML names are upper case by the standard,
    /// lower or mixed case in practice).
    fn find_beside(&self, beside: &str, name: &str) -> Option<String> {
        let dir = beside.rsplit_once('/').map(|(d, _)| d).unwrap_or("");
        let want = if dir.is_empty() {
            name.to_string()
        } else {
            format!("{dir}/{name}")
        };
        let names = self.list();
        if names.contains(&want) {
            return Some(want);
        }
        names.into_iter().find(|n| n.eq_ignore_ascii_case(&want))
    }
}

/// Files held in memory.
#[derive(Clone, Debug, Default)]
pub struct MemVfs {
    pub files: BTreeMap<String, Vec<u8>>,
}

impl MemVfs {
    pub fn new() -> MemVfs {
        MemVfs::default()
    }
    pub fn with(mut self, name: &str, bytes: impl Into<Vec<u8>>) -> MemVfs {
        self.files.insert(name.to_string(), bytes.into());
        self
    }
}

impl Vfs for MemVfs {
    fn list(&self) -> Vec<String> {
        self.files.keys().cloned().collect()
    }
    fn read(&self, name: &str) -> Result<Vec<u8>, FieldsError> {
        self.files
            .get(name)
            .cloned()
            .ok_or_else(|| FieldsError::Missing {
                file: name.to_string(),
                what: "file".to_string(),
                name: name.to_string(),
            })
    }
}

/// The files inside a zip archive, read whole when opened (held as a
/// [`MemVfs`]).
pub struct ZipVfs(MemVfs);

impl ZipVfs {
    /// Opens and inflates every file of the archive `file`; a corrupt or
    /// truncated archive (or member) is refused, naming it.
    pub fn new(file: &str, bytes: Vec<u8>) -> Result<ZipVfs, FieldsError> {
        use std::io::Read as _;
        let zerr = |message: String| FieldsError::Zip {
            file: file.to_string(),
            message,
        };
        let mut z =
            zip::ZipArchive::new(std::io::Cursor::new(bytes)).map_err(|e| zerr(e.to_string()))?;
        let mut files = BTreeMap::new();
        for i in 0..z.len() {
            let mut f = z
                .by_index(i)
                .map_err(|e| zerr(format!("member {i}: {e}")))?;
            if f.is_dir() {
                continue;
            }
            let name = f.name().replace('\\', "/");
            let mut data = Vec::with_capacity(f.size().min(1 << 28) as usize);
            f.read_to_end(&mut data)
                .map_err(|e| zerr(format!("member `{name}`: {e}")))?;
            files.insert(name, data);
        }
        Ok(ZipVfs(MemVfs { files }))
    }
}

impl Vfs for ZipVfs {
    fn list(&self) -> Vec<String> {
        self.0.list()
    }
    fn read(&self, name: &str) -> Result<Vec<u8>, FieldsError> {
        self.0.read(name)
    }
}
